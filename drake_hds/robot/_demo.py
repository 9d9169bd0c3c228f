"""A frontal grasp-and-lift of the upright book by joint-space PD: the plant's physics check.

This is not one of the paper's skills (those are movement primitives coordinated by activation
dynamics); it is a fixed joint-space plan that shows the plant can hold the book by friction:
approach, close, lift, hold.  The test suite and ``benchmarks/bench_plant.py`` use it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_hds.robot._control import JointPdController, JointPdGains, add_joint_pd_controller
from drake_hds.robot._ik import solve_arm_ik
from drake_hds.robot._scene import FRONTAL_PRE_GRASP_Q_ARM, RobotScene


@dataclass(frozen=True)
class GraspPlanConfig:
    """Numbers of :func:`frontal_grasp_plan`.

    Attributes:
        preshape: proximal flexion of the three fingers during the approach, rad.
        close: commanded proximal flexion when closing, rad; beyond the contact angle
            (about 1.44 rad on the 0.03 m book) so that the PD error squeezes.
        depth: grasp centre behind the book's spine face along the book's +x, m (the palm
            stops short of the spine so that the knuckles do not push the book).
        lift: commanded rise of the hand, m (the PD under the book's weight lags a few cm).
        t_settle, t_approach, t_wait, t_close, t_grip, t_lift, t_hold: phase durations, s.
    """

    preshape: float = 0.6
    close: float = 1.7
    depth: float = 0.025
    lift: float = 0.18
    t_settle: float = 0.3
    t_approach: float = 1.0
    t_wait: float = 0.3
    t_close: float = 0.6
    t_grip: float = 0.3
    t_lift: float = 1.0
    t_hold: float = 2.0

    def phase_times(self) -> dict[str, float]:
        """Start time (s) of each phase, and ``"end"``."""
        names = ("settle", "approach", "wait", "close", "grip", "lift", "hold")
        times, t = {}, 0.0
        for name in names:
            times[name] = t
            t += getattr(self, f"t_{name}")
        times["end"] = t
        return times


def frontal_grasp_plan(
    scene: RobotScene, *, config: GraspPlanConfig | None = None
) -> tuple[PiecewisePolynomial, dict[str, float]]:
    """Desired actuated positions (11, actuator order) for a frontal grasp and lift.

    The default pose of the scene's one object, the book (frame B), fixes the targets: the
    hand frame G goes to p_WG = p_WB + R_WB (-(0.085 - depth), 0, 0) with z_G = x_B (towards
    the spine), x_G = z_B, y_G = -y_B, from :data:`FRONTAL_PRE_GRASP_Q_ARM` (0.25 m in front
    of the book in the book_upright scene; the plan is for that scene's book), then up by
    ``lift``.  Joint targets come from :func:`solve_arm_ik`; between knots the command is
    linear in joint space.

    Returns:
        (trajectory, phase start times).

    Raises:
        ValueError: a target is unreachable.
    """
    config = GraspPlanConfig() if config is None else config
    plant = scene.plant
    context = plant.CreateDefaultContext()
    X_WB = scene.object_body().EvalPoseInWorld(context)
    R_WB = X_WB.rotation().matrix()
    half_depth = 0.085
    R_WG = RotationMatrix(np.column_stack([R_WB[:, 2], -R_WB[:, 1], R_WB[:, 0]]))
    p_WG = X_WB.translation() + R_WB @ np.array([-(half_depth - config.depth), 0.0, 0.0])
    q0 = FRONTAL_PRE_GRASP_Q_ARM
    q_grasp = solve_arm_ik(scene, X_WG=RigidTransform(R_WG, p_WG), q_arm_guess=q0)
    q_lift = solve_arm_ik(
        scene,
        X_WG=RigidTransform(R_WG, p_WG + np.array([0.0, 0.0, config.lift])),
        q_arm_guess=q_grasp,
    )
    spread = scene.nominal_q_hand[0]
    hand_open = np.array([spread, 0.0, 0.0, 0.0])
    hand_pre = np.array([spread, config.preshape, config.preshape, config.preshape])
    hand_close = np.array([spread, config.close, config.close, config.close])
    times = config.phase_times()
    knots = [
        (times["settle"], q0, hand_open),
        (times["approach"], q0, hand_pre),
        (times["wait"], q_grasp, hand_pre),
        (times["close"], q_grasp, hand_pre),
        (times["grip"], q_grasp, hand_close),
        (times["lift"], q_grasp, hand_close),
        (times["hold"], q_lift, hand_close),
        (times["end"], q_lift, hand_close),
    ]
    trajectory = PiecewisePolynomial.FirstOrderHold(
        [t for t, _, _ in knots], np.column_stack([np.r_[qa, qh] for _, qa, qh in knots])
    )
    return trajectory, times


def add_frontal_grasp_demo(
    builder: DiagramBuilder,
    *,
    scene: RobotScene,
    config: GraspPlanConfig | None = None,
    gains: JointPdGains | None = None,
) -> tuple[JointPdController, dict[str, float]]:
    """Adds the PD controller and the :func:`frontal_grasp_plan` source to ``builder``.

    Returns:
        (controller, phase start times).
    """
    trajectory, times = frontal_grasp_plan(scene, config=config)
    controller = add_joint_pd_controller(builder, scene=scene, gains=gains)
    source = builder.AddSystem(TrajectorySource(trajectory))
    source.set_name("frontal_grasp_plan")
    builder.Connect(source.get_output_port(), controller.get_desired_position_input_port())
    return controller, times
