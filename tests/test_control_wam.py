"""TaskSpaceInverseDynamics on the WAM + BarrettHand scene (discrete SAP plant, 1 ms).

Torques are checked against Eq. 2 written out with the plant's M, C v and gravity and the
robot package's own hand coupling matrix; tracking, finger tasks and joint-limit avoidance are
checked in simulation with the book standing on the table.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from test_control_models import limit_gradient

from drake_hds.control import AddTaskSpaceController, TaskSpaceControllerConfig
from drake_hds.primitives.task_coordinates import JointPositions, RelativePosition
from drake_hds.robot import (
    FRONTAL_PRE_GRASP_Q_ARM,
    HAND_COUPLINGS,
    add_robot_scene,
    hand_coupling_matrix,
    set_robot_configuration,
)

kV = JacobianWrtVariable.kV


def _couplings(scene):
    plant = scene.plant
    return [
        (plant.GetJointByName(f, scene.hand), plant.GetJointByName(leader, scene.hand), r)
        for f, (leader, r) in HAND_COUPLINGS.items()
    ]


def _build(commands, activations, config=None, disturbance=None):
    """Scene + controller with a hand-position task (book frame) and a finger task.

    ``disturbance``: (joint index in the arm, torque N m), an external generalized force the
    controller does not know about, applied through the plant's applied_generalized_force.
    """
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    plant = scene.plant
    if disturbance is not None:
        tau = np.zeros(plant.num_velocities())
        tau[scene.arm_joints[disturbance[0]].velocity_start()] = disturbance[1]
        source = builder.AddSystem(ConstantVectorSource(tau))
        builder.Connect(source.get_output_port(), plant.get_applied_generalized_force_input_port())
    tasks = [
        RelativePosition(
            plant,
            name="xyz_hand_book",
            frame_A=scene.objects["book"].body_frame(),
            frame_B=scene.hand_frame,
        ),
        JointPositions(plant, name="fingers", joints=scene.hand_actuated_joints[1:]),
    ]
    controller = AddTaskSpaceController(
        builder,
        plant=plant,
        arm_joints=scene.arm_joints,
        hand_joints=scene.hand_actuated_joints,
        couplings=_couplings(scene),
        tasks=tasks,
        config=config,
    )
    for task in tasks:
        cmd = builder.AddSystem(ConstantVectorSource(np.asarray(commands[task.name], float)))
        act = builder.AddSystem(ConstantVectorSource([float(activations[task.name])]))
        builder.Connect(cmd.get_output_port(), controller.get_task_command_input_port(task.name))
        builder.Connect(act.get_output_port(), controller.get_activation_input_port(task.name))
    diagram = builder.Build()
    return diagram, scene, controller, tasks


@pytest.mark.parametrize("seed", range(3))
def test_wam_torque_matches_independent_formula(seed):
    rng = np.random.default_rng(seed)
    cfg = TaskSpaceControllerConfig()
    commands = {"xyz_hand_book": rng.normal(size=3) * 0.1, "fingers": rng.normal(size=3)}
    activations = {"xyz_hand_book": rng.uniform(0.2, 1.0), "fingers": rng.uniform(0.2, 1.0)}
    diagram, scene, controller, tasks = _build(commands, activations, cfg)
    plant = scene.plant
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    q_arm = FRONTAL_PRE_GRASP_Q_ARM + rng.uniform(-0.3, 0.3, 7)
    set_robot_configuration(scene, pc, q_arm=q_arm, q_hand=rng.uniform(0.4, 1.2, 4))
    # Velocities consistent with the couplings: v_robot = N_c v_actuated.
    N_c = hand_coupling_matrix(scene)
    robot_v = np.array(scene.robot_velocity_indices)
    v = plant.GetVelocities(pc)
    v[robot_v] = N_c @ rng.normal(size=11) * 0.5
    plant.SetVelocities(pc, v)
    x = plant.GetPositionsAndVelocities(pc)

    # Eq. 2 written out.
    H, B_frame = scene.hand_frame, scene.objects["book"].body_frame()
    J_pos = plant.CalcJacobianTranslationalVelocity(pc, kV, H, np.zeros((3, 1)), B_frame, B_frame)
    b_pos = plant.CalcBiasTranslationalAcceleration(pc, kV, H, np.zeros((3, 1)), B_frame, B_frame)[
        :, 0
    ]
    fingers = scene.hand_actuated_joints[1:]
    J_f = np.zeros((3, plant.num_velocities()))
    for i, joint in enumerate(fingers):
        J_f[i, joint.velocity_start()] = 1.0
    J = np.vstack([J_pos, J_f]) @ np.eye(plant.num_velocities())[:, robot_v] @ N_c
    bias = np.concatenate([b_pos, np.zeros(3)])
    ydot_des = np.concatenate([commands["xyz_hand_book"], commands["fingers"]])
    a = np.array([activations["xyz_hand_book"]] * 3 + [activations["fingers"]] * 3)
    a_y = -cfg.task_gain * (np.vstack([J_pos, J_f]) @ v - ydot_des)

    def weights(lam):
        n2 = np.einsum("ij,ij->i", J, J)
        return a * (0.01 * lam) ** (1 - a) + lam * a / n2

    def pinv(w, lam):
        sw = np.sqrt(w)
        A = np.vstack([sw[:, None] * J, np.sqrt(lam) * np.eye(11)])
        rhs = np.vstack([np.diag(sw), np.zeros((11, 6))])
        return np.linalg.lstsq(A, rhs, rcond=None)[0]

    J_pinv = pinv(weights(cfg.regularization), cfg.regularization)
    N = np.eye(11) - pinv(weights(cfg.null_space_regularization), cfg.null_space_regularization) @ J
    q_act = x[scene.actuated_position_indices]
    lo = np.array([j.position_lower_limits()[0] for j in scene.actuated_joints])
    hi = np.array([j.position_upper_limits()[0] for j in scene.actuated_joints])
    grad = limit_gradient(q_act, lo, hi, cfg.joint_limit_margin)
    v_act = v[scene.actuated_velocity_indices]
    xi = cfg.joint_damping * v_act + cfg.joint_limit_gain * grad
    vdot_act = J_pinv @ (a_y - bias) - N @ xi
    M = plant.CalcMassMatrix(pc)
    h = plant.CalcBiasTerm(pc) - plant.CalcGravityGeneralizedForces(pc)
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() == 1:
            h[joint.velocity_start()] += joint.default_damping() * v[joint.velocity_start()]
    arm_v = np.array(scene.arm_velocity_indices)
    tau_robot = (M[:, arm_v] @ vdot_act[:7] + h)[robot_v]
    expected = N_c.T @ tau_robot
    expected[7:] += cfg.hand_joint_inertia * vdot_act[7:]

    cc = controller.GetMyContextFromRoot(context)
    actual = controller.get_actuation_output_port().Eval(
        cc
    ) + controller.get_saturation_output_port().Eval(cc)
    np.testing.assert_allclose(actual, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())


def test_wam_tracks_constant_hand_velocity():
    # Hand 0.25 m in front of the upright book, moving away from it and up at 0.1 m/s.
    command = np.array([-0.06, 0.05, 0.06])
    diagram, scene, controller, tasks = _build(
        {"xyz_hand_book": command, "fingers": np.zeros(3)},
        {"xyz_hand_book": 1.0, "fingers": 0.0},
    )
    simulator = Simulator(diagram)
    pc = scene.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    set_robot_configuration(scene, pc, q_hand=np.array([0.0, 0.5, 0.5, 0.5]))
    y0 = tasks[0].CalcY(scene.plant, pc)
    simulator.AdvanceTo(0.5)
    ydot = tasks[0].CalcYdot(scene.plant, pc)
    error = np.linalg.norm(ydot - command)
    assert error < 0.05 * np.linalg.norm(command), (ydot, command)
    # The hand moved as commanded (the book stayed put) and no torque saturated.
    np.testing.assert_allclose(tasks[0].CalcY(scene.plant, pc) - y0, 0.5 * command, atol=0.01)
    cc = controller.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_allclose(controller.get_saturation_output_port().Eval(cc), 0.0, atol=0)


def test_wam_finger_task_tracks_closing_velocity():
    command = np.array([0.6, 0.6, 0.6])
    diagram, scene, _, tasks = _build(
        {"xyz_hand_book": np.zeros(3), "fingers": command},
        {"xyz_hand_book": 1.0, "fingers": 1.0},
    )
    simulator = Simulator(diagram)
    pc = scene.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    set_robot_configuration(scene, pc, q_hand=np.array([0.0, 0.4, 0.4, 0.4]))
    simulator.AdvanceTo(0.4)
    ydot = tasks[1].CalcYdot(scene.plant, pc)
    assert np.linalg.norm(ydot - command) < 0.05 * np.linalg.norm(command), ydot
    # The coupled distal joints follow (physics: SAP coupler constraints).
    for name, (leader, ratio) in HAND_COUPLINGS.items():
        if leader == "bh_j11":
            continue
        follower = scene.plant.GetJointByName(name, scene.hand)
        lead = scene.plant.GetJointByName(leader, scene.hand)
        np.testing.assert_allclose(follower.get_angle(pc), ratio * lead.get_angle(pc), atol=5e-3)


def _closest_to_limit(joint_index, start, torque, config=None, hold_hand=False):
    diagram, scene, controller, tasks = _build(
        {"xyz_hand_book": np.zeros(3), "fingers": np.zeros(3)},
        {"xyz_hand_book": 1.0 if hold_hand else 0.0, "fingers": 0.0},
        config=config,
        disturbance=(joint_index, torque),
    )
    simulator = Simulator(diagram)
    pc = scene.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    q_arm = FRONTAL_PRE_GRASP_Q_ARM.copy()
    q_arm[joint_index] = start
    set_robot_configuration(scene, pc, q_arm=q_arm, q_hand=np.array([0.0, 0.5, 0.5, 0.5]))
    joint = scene.arm_joints[joint_index]
    lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
    closest = np.inf
    hand_speed = 0.0
    for _ in range(150):
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.01)
        q = joint.get_angle(pc)
        closest = min(closest, q - lo, hi - q)
        hand_speed = max(hand_speed, np.linalg.norm(tasks[0].CalcYdot(scene.plant, pc)))
    return closest, abs(joint.get_angular_rate(pc)), hand_speed


@pytest.mark.parametrize(
    ("joint_index", "start", "torque", "hold_hand"),
    [(3, 2.5, 8.0, False), (1, -1.5, -20.0, False), (6, 2.4, 0.1, True)],
)
def test_wam_joint_limit_avoidance_keeps_driven_joint_inside(joint_index, start, torque, hold_hand):
    """A joint driven towards its limit by a constant external torque (unknown to the
    controller) stops at least 0.05 rad inside the limit; without the joint-limit gradient
    (damping only) the same drive takes it to the limit. For J7 the hand-position task is
    active meanwhile (the joint-limit push acts in its null space)."""
    closest, final_rate, _ = _closest_to_limit(joint_index, start, torque, None, hold_hand)
    assert closest >= 0.05, closest
    assert final_rate < 0.05, final_rate
    without, _, _ = _closest_to_limit(
        joint_index, start, torque, TaskSpaceControllerConfig(joint_limit_gain=0.0), hold_hand
    )
    assert without < 0.05, without


def test_wam_velocity_limits_clip_the_arm_and_leave_the_hand():
    rng = np.random.default_rng(7)
    commands = {"xyz_hand_book": np.array([0.5, -0.3, 0.2]), "fingers": np.full(3, 2.0)}
    activations = {"xyz_hand_book": 1.0, "fingers": 1.0}
    limited = TaskSpaceControllerConfig(joint_velocity_gain=100.0, joint_velocity_limit_scale=1.5)
    free_diagram, scene, free, _ = _build(commands, activations)
    lim_diagram, lim_scene, lim, _ = _build(commands, activations, limited)
    v_max = np.array([j.velocity_upper_limits()[0] for j in scene.arm_joints])
    clipped = 0
    for _ in range(5):
        q_arm = FRONTAL_PRE_GRASP_Q_ARM + rng.uniform(-0.3, 0.3, 7)
        v_arm = rng.uniform(-2.0, 2.0, 7) * v_max
        vdots = []
        for diagram, s, controller in ((free_diagram, scene, free), (lim_diagram, lim_scene, lim)):
            context = diagram.CreateDefaultContext()
            pc = s.plant.GetMyMutableContextFromRoot(context)
            set_robot_configuration(s, pc, q_arm=q_arm, q_hand=np.full(4, 0.5))
            v = s.plant.GetVelocities(pc)
            v[[j.velocity_start() for j in s.arm_joints]] = v_arm
            s.plant.SetVelocities(pc, v)
            vdots.append(controller.CalcDesiredAcceleration(
                controller.GetMyContextFromRoot(context)))
        vdot_free, vdot_lim = vdots
        low, high = 100.0 * (-1.5 * v_max - v_arm), 100.0 * (1.5 * v_max - v_arm)
        np.testing.assert_allclose(vdot_lim[:7], np.clip(vdot_free[:7], low, high), rtol=1e-12)
        np.testing.assert_array_equal(vdot_lim[7:], vdot_free[7:])
        clipped += int(np.sum((vdot_free[:7] < low) | (vdot_free[:7] > high)))
    assert clipped > 0  # the draws include joints beyond 1.5 v_max, which must be slowed
