"""Inverse kinematics of the WAM for a desired hand-frame pose."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from drake_hds.robot._scene import RobotScene, set_robot_configuration


def solve_arm_ik(
    scene: RobotScene,
    *,
    X_WG: RigidTransform,
    q_arm_guess: np.ndarray | None = None,
    q_hand: np.ndarray | None = None,
    position_tolerance: float = 1e-6,
    angle_tolerance: float = 1e-5,
) -> np.ndarray:
    """Arm joint angles that put ``scene.hand_frame`` (G) at the world pose ``X_WG``.

    Solves a nonlinear program: joint limits, |p_WG - p_WG_desired| per axis within
    ``position_tolerance`` and the angle between R_WG and the desired rotation within
    ``angle_tolerance``, minimising the distance to ``q_arm_guess`` (so nearby targets give
    nearby solutions).  The hand and the other bodies stay where ``q_hand`` and the plant's
    defaults put them.

    Args:
        scene: the robot scene.
        X_WG: desired pose of the hand frame in the world.
        q_arm_guess: (7,) initial guess and cost centre; default ``scene.nominal_q_arm`` (the
            ready posture).
        q_hand: (4,) actuated hand joints held fixed; default ``scene.nominal_q_hand``.
        position_tolerance: m.
        angle_tolerance: rad.

    Returns:
        (7,) arm joint angles, rad.

    Raises:
        ValueError: the pose is not reachable within the tolerances (or the guess is bad).
    """
    plant = scene.plant
    q_guess = scene.nominal_q_arm if q_arm_guess is None else np.asarray(q_arm_guess, float)
    context = plant.CreateDefaultContext()
    set_robot_configuration(scene, context, q_arm=q_guess, q_hand=q_hand)
    ik = InverseKinematics(plant, with_joint_limits=True)
    q = ik.q()
    p = X_WG.translation()
    ik.AddPositionConstraint(
        frameB=scene.hand_frame,
        p_BQ=np.zeros(3),
        frameA=plant.world_frame(),
        p_AQ_lower=p - position_tolerance,
        p_AQ_upper=p + position_tolerance,
    )
    ik.AddOrientationConstraint(
        frameAbar=plant.world_frame(),
        R_AbarA=X_WG.rotation(),
        frameBbar=scene.hand_frame,
        R_BbarB=RotationMatrix(),
        theta_bound=angle_tolerance,
    )
    prog = ik.get_mutable_prog()
    q0 = plant.GetPositions(context)
    arm_q = scene.arm_position_indices
    fixed = [i for i in range(plant.num_positions()) if i not in set(arm_q)]
    prog.AddBoundingBoxConstraint(q0[fixed], q0[fixed], q[fixed])
    prog.AddQuadraticErrorCost(np.eye(len(arm_q)), q_guess, q[arm_q])
    result = Solve(prog, q0)
    if not result.is_success():
        raise ValueError(
            f"X_WG: hand pose at p = {np.round(p, 4).tolist()} is not reachable from "
            f"q_arm_guess = {np.round(q_guess, 3).tolist()} ({result.get_solution_result()})"
        )
    return result.GetSolution(q)[arm_q]
