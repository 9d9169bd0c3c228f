"""TaskSpaceInverseDynamics on a small test arm with a two-finger gripper and a free box.

The expected torques are computed here another way: M, C v, gravity and damping from the
plant's separate functions, Jacobians straight from the plant (not through the task
coordinates), the pseudo-inverses by regularized least squares (numpy lstsq), and the
blending law written out.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import ConstantVectorSource
from test_control_models import (
    ARM_JOINTS,
    HAND_JOINTS,
    hand_frame,
    limit_gradient,
    make_test_diagram_plant,
    make_test_plant,
    random_state,
)

from drake_hds.control import (
    AddTaskSpaceController,
    TaskSpaceControllerConfig,
    TaskSpaceInverseDynamics,
)
from drake_hds.errors import SimulationDivergedError
from drake_hds.primitives.task_coordinates import (
    JointPositions,
    RelativeOrientation,
    RelativePosition,
)

kV = JacobianWrtVariable.kV


def _tasks(plant, box):
    H = hand_frame(plant)
    return [
        RelativePosition(plant, name="xyz_hand_object", frame_A=box.body_frame(), frame_B=H),
        RelativeOrientation(plant, name="hand_rotation", frame_A=plant.world_frame(), frame_B=H),
        JointPositions(
            plant, name="fingers", joints=[plant.GetJointByName(j) for j in HAND_JOINTS]
        ),
    ]


def _controller(plant, box, config=None, tasks=None, hand=True):
    return TaskSpaceInverseDynamics(
        plant,
        arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
        hand_joints=[plant.GetJointByName(j) for j in HAND_JOINTS] if hand else [],
        tasks=_tasks(plant, box) if tasks is None else tasks,
        config=config,
    )


def _fix_inputs(controller, context, x, commands, activations):
    controller.get_plant_state_input_port().FixValue(context, x)
    for task in controller.tasks:
        controller.get_task_command_input_port(task.name).FixValue(context, commands[task.name])
        controller.get_activation_input_port(task.name).FixValue(context, [activations[task.name]])


def _commanded_torque(controller, context):
    """Unsaturated torque = actuation + saturation."""
    return controller.get_actuation_output_port().Eval(
        context
    ) + controller.get_saturation_output_port().Eval(context)


def _regularized_pinv(J, w, lam):
    """argmin_X |W^(1/2) (J X - I)|^2 + lam |X|^2 by least squares on the stacked system."""
    m, n = J.shape
    sw = np.sqrt(w)
    A = np.vstack([sw[:, None] * J, np.sqrt(lam) * np.eye(n)])
    B = np.vstack([np.diag(sw), np.zeros((n, m))])
    return np.linalg.lstsq(A, B, rcond=None)[0]


def _rcs_weight(a, row, lam):
    return a * (0.01 * lam) ** (1.0 - a) + lam * a / max(row @ row, 1e-12)


def _expected_torque(plant, box, x, commands, activations, cfg: TaskSpaceControllerConfig):
    """Eq. 2 written out with quantities taken from the plant directly."""
    nq = plant.num_positions()
    # The tasks see the box's twist scaled down to the followed speeds; M and h do not
    # depend on it (the box is not connected to the robot).
    x_true = x
    x = x.copy()
    start = nq + box.floating_velocities_start_in_v()
    w, u = np.linalg.norm(x[start : start + 3]), np.linalg.norm(x[start + 3 : start + 6])
    x[start : start + 6] *= min(1.0, cfg.followed_angular_speed / w,
                                cfg.followed_linear_speed / u)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    q, v = x[:nq], x[nq:]
    arm = [plant.GetJointByName(j) for j in ARM_JOINTS]
    hand = [plant.GetJointByName(j) for j in HAND_JOINTS]
    R = np.array([j.velocity_start() for j in arm + hand])
    qR = np.array([j.position_start() for j in arm + hand])
    n_arm = len(arm)
    H = hand_frame(plant)
    A = box.body_frame()
    W = plant.world_frame()
    zero = np.zeros((3, 1))
    J_pos = plant.CalcJacobianTranslationalVelocity(context, kV, H, zero, A, A)
    b_pos = plant.CalcBiasTranslationalAcceleration(context, kV, H, zero, A, A)[:, 0]
    J_rot = plant.CalcJacobianAngularVelocity(context, kV, H, W, W)
    b_rot = plant.CalcBiasSpatialAcceleration(context, kV, H, np.zeros(3), W, W).rotational()
    J_fing = np.zeros((2, plant.num_velocities()))
    J_fing[0, hand[0].velocity_start()] = 1.0
    J_fing[1, hand[1].velocity_start()] = 1.0
    blocks = [
        ("xyz_hand_object", J_pos, b_pos),
        ("hand_rotation", J_rot, b_rot),
        ("fingers", J_fing, np.zeros(2)),
    ]
    J = np.vstack([b[1] for b in blocks])
    bias = np.concatenate([b[2] for b in blocks])
    k = np.concatenate(
        [np.full(b[1].shape[0], cfg.task_gains.get(b[0], cfg.task_gain)) for b in blocks]
    )
    ydot_des = np.concatenate([commands[b[0]] for b in blocks])
    a = np.concatenate([np.full(b[1].shape[0], activations[b[0]]) for b in blocks])
    a_y = -k * (J @ v - ydot_des)
    J_R = J[:, R]
    w = np.array([_rcs_weight(ai, row, cfg.regularization) for ai, row in zip(a, J_R, strict=True)])
    w_N = np.array(
        [
            _rcs_weight(ai, row, cfg.null_space_regularization)
            for ai, row in zip(a, J_R, strict=True)
        ]
    )
    J_pinv = _regularized_pinv(J_R, w, cfg.regularization)
    N = np.eye(len(R)) - _regularized_pinv(J_R, w_N, cfg.null_space_regularization) @ J_R
    lo = np.array([j.position_lower_limits()[0] for j in arm + hand])
    hi = np.array([j.position_upper_limits()[0] for j in arm + hand])
    grad = limit_gradient(q[qR], lo, hi, cfg.joint_limit_margin)
    xi = cfg.joint_damping * v[R] + cfg.joint_limit_gain * grad
    vdot_R = J_pinv @ (a_y - bias) - N @ xi
    plant.SetPositionsAndVelocities(context, x_true)
    M = plant.CalcMassMatrix(context)
    h = plant.CalcBiasTerm(context)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    damping = np.zeros(plant.num_velocities())
    for j in arm + hand:
        damping[j.velocity_start()] = j.default_damping() * v[j.velocity_start()]
    T_R = M[np.ix_(R, R[:n_arm])] @ vdot_R[:n_arm] + h[R] - tau_g[R] + damping[R]
    T_R[n_arm:] += cfg.hand_joint_inertia * vdot_R[n_arm:]
    u = np.zeros(plant.num_actuated_dofs())
    for j, T in zip(arm + hand, T_R, strict=True):
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            if actuator.joint().index() == j.index():
                u[actuator.input_start()] = T
    return u


def _random_inputs(controller, rng):
    commands = {t.name: rng.normal(size=t.num_ydot) for t in controller.tasks}
    activations = {t.name: float(rng.uniform(0.05, 1.0)) for t in controller.tasks}
    return commands, activations


@pytest.mark.parametrize("seed", range(5))
def test_torque_matches_independent_formula(seed):
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    # Followed speeds that the random box twist exceeds in some seeds and not in others.
    cfg = TaskSpaceControllerConfig(task_gains={"fingers": 7.0}, followed_angular_speed=3.0,
                                    followed_linear_speed=1.5)
    controller = _controller(plant, box, cfg)
    context = controller.CreateDefaultContext()
    x = random_state(plant, rng)
    # Push two joints into their limit zones so that the joint-limit gradient is exercised.
    q_j2 = plant.GetJointByName("j2").position_start()
    q_f1 = plant.GetJointByName("f1").position_start()
    x[q_j2] = 1.9
    x[q_f1] = -0.05
    commands, activations = _random_inputs(controller, rng)
    if seed == 0:
        activations["hand_rotation"] = 1.0
    _fix_inputs(controller, context, x, commands, activations)
    expected = _expected_torque(plant, box, x, commands, activations, cfg)
    actual = _commanded_torque(controller, context)
    np.testing.assert_allclose(actual, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())
    limits = np.array(
        [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    )
    np.testing.assert_allclose(
        controller.get_actuation_output_port().Eval(context),
        np.clip(expected, -limits, limits),
        rtol=1e-8,
        atol=1e-8 * np.abs(expected).max(),
    )
    B = plant.MakeActuationMatrix()
    np.testing.assert_allclose(
        controller.get_generalized_force_output_port().Eval(context),
        B @ controller.get_actuation_output_port().Eval(context),
        rtol=0,
        atol=1e-12,
    )


def test_torque_with_zero_velocity_and_no_task_is_gravity_compensation():
    # Independent of Eq. 2's task terms: with v = 0 and every activation 0 the torque must
    # equal plant.CalcInverseDynamics at vdot = 0 (gravity) on the controlled joints.
    plant, _, box = make_test_plant()
    controller = _controller(plant, box)
    context = controller.CreateDefaultContext()
    x = random_state(plant, np.random.default_rng(11))
    x[plant.num_positions() :] = 0.0
    commands = {t.name: np.ones(t.num_ydot) for t in controller.tasks}
    activations = {t.name: 0.0 for t in controller.tasks}
    _fix_inputs(controller, context, x, commands, activations)
    pc = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(pc, x)
    tau = -plant.CalcGravityGeneralizedForces(pc)
    B = plant.MakeActuationMatrix()
    expected = B.T @ tau  # every joint of the test arm is actuated
    np.testing.assert_allclose(
        _commanded_torque(controller, context), expected, rtol=1e-10, atol=1e-12
    )


@pytest.mark.parametrize("blending", ["rcs", "paper"])
def test_inactive_task_has_no_effect(blending):
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(21)
    cfg = TaskSpaceControllerConfig(blending=blending)
    all_tasks = _tasks(plant, box)
    with_task = _controller(plant, box, cfg, tasks=all_tasks)
    without = _controller(plant, box, cfg, tasks=all_tasks[:1] + all_tasks[2:])
    x = random_state(plant, rng)
    commands, activations = _random_inputs(with_task, rng)
    activations["hand_rotation"] = 0.0
    commands["hand_rotation"] = 50.0 * np.ones(3)
    c1 = with_task.CreateDefaultContext()
    _fix_inputs(with_task, c1, x, commands, activations)
    c2 = without.CreateDefaultContext()
    del commands["hand_rotation"], activations["hand_rotation"]
    _fix_inputs(without, c2, x, commands, activations)
    T1 = _commanded_torque(with_task, c1)
    T2 = _commanded_torque(without, c2)
    assert np.linalg.norm(T1 - T2) < 1e-6 * np.linalg.norm(T2)


def _sweep(plant, box, blending, x, commands, activations, swept="xyz_hand_object"):
    cfg = TaskSpaceControllerConfig(blending=blending)
    controller = _controller(plant, box, cfg)
    context = controller.CreateDefaultContext()
    torques = []
    for a in np.linspace(0.0, 1.0, 1001):
        activations = dict(activations, **{swept: float(a)})
        _fix_inputs(controller, context, x, commands, activations)
        torques.append(_commanded_torque(controller, context).copy())
    return np.array(torques)


def test_activation_sweep_is_smooth_and_paper_law_is_not():
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(31)
    x = random_state(plant, rng, speed=0.5)
    commands = {
        "xyz_hand_object": np.array([0.2, -0.1, 0.15]),
        "hand_rotation": np.zeros(3),
        "fingers": np.zeros(2),
    }
    activations = {"xyz_hand_object": 0.0, "hand_rotation": 0.3, "fingers": 1.0}
    jumps = {}
    for blending in ("rcs", "paper"):
        T = _sweep(plant, box, blending, x, commands, activations)
        span = np.abs(T[-1] - T[0]).max()
        assert span > 1.0  # the swept task matters (N m)
        jumps[blending] = np.abs(np.diff(T, axis=0)).max() / span
    # Largest change per 1e-3 of activation, relative to the total change: bounded for the
    # Rcs law; the paper's w = a switches most of the task on within the first steps.
    assert jumps["rcs"] < 0.02, jumps
    assert jumps["paper"] > 10 * jumps["rcs"], jumps


def _task_acceleration_locked_fingers(plant, controller, context, x, task):
    """ydotdot = J vdot + Jdot v with vdot_arm from the plant's arm dynamics (fingers locked)
    under the controller's commanded arm torque."""
    pc = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(pc, x)
    arm = np.array([plant.GetJointByName(j).velocity_start() for j in ARM_JOINTS])
    M = plant.CalcMassMatrix(pc)
    h = plant.CalcBiasTerm(pc) - plant.CalcGravityGeneralizedForces(pc)
    v = x[plant.num_positions() :]
    for j in ARM_JOINTS + HAND_JOINTS:
        joint = plant.GetJointByName(j)
        h[joint.velocity_start()] += joint.default_damping() * v[joint.velocity_start()]
    B = plant.MakeActuationMatrix()
    tau = B @ _commanded_torque(controller, context)
    vdot_arm = np.linalg.solve(M[np.ix_(arm, arm)], tau[arm] - h[arm])
    J = task.CalcJacobian(plant, pc)
    return J[:, arm] @ vdot_arm + task.CalcBias(plant, pc)


def test_null_space_does_not_disturb_active_task():
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(41)
    x = random_state(plant, rng, speed=2.0)
    x[plant.GetJointByName("j3").position_start()] = 2.75  # deep in the limit zone
    tasks = _tasks(plant, box)[:1]
    commands = {"xyz_hand_object": np.array([0.1, 0.0, -0.05])}
    activations = {"xyz_hand_object": 1.0}
    results = {}
    for label, cfg in (
        ("with", TaskSpaceControllerConfig()),
        ("without", TaskSpaceControllerConfig(joint_damping=0.0, joint_limit_gain=0.0)),
    ):
        controller = _controller(plant, box, cfg, tasks=tasks)
        context = controller.CreateDefaultContext()
        _fix_inputs(controller, context, x, commands, activations)
        results[label] = (
            _task_acceleration_locked_fingers(plant, controller, context, x, tasks[0]),
            controller.CalcDesiredAcceleration(context),
        )
    null_space_acc = np.abs(results["with"][1] - results["without"][1])[: len(ARM_JOINTS)]
    assert null_space_acc.max() > 5.0  # the null-space term is large (rad/s^2) ...
    # ... and changes the task acceleration by less than 1e-6 m/s^2.
    np.testing.assert_allclose(results["with"][0], results["without"][0], rtol=0, atol=1e-6)


def test_saturation_is_reported():
    plant, _, box = make_test_plant()
    controller = _controller(plant, box)
    context = controller.CreateDefaultContext()
    x = random_state(plant, np.random.default_rng(51), speed=0.0)
    commands = {t.name: np.zeros(t.num_ydot) for t in controller.tasks}
    commands["xyz_hand_object"] = np.array([50.0, 0.0, 0.0])
    activations = {t.name: 1.0 for t in controller.tasks}
    _fix_inputs(controller, context, x, commands, activations)
    u = controller.get_actuation_output_port().Eval(context)
    s = controller.get_saturation_output_port().Eval(context)
    limits = np.array(
        [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    )
    assert np.any(s != 0.0)
    assert np.all(np.abs(u) <= limits)
    saturated = s != 0.0
    np.testing.assert_allclose(np.abs(u[saturated]), limits[saturated], rtol=0, atol=0)
    np.testing.assert_allclose(np.sign(s[saturated]), np.sign(u[saturated]), atol=0)


def _tracking_diagram(command, joint_velocity=None):
    builder, plant, _, box = make_test_diagram_plant(time_step=1e-3)
    task = RelativePosition(
        plant, name="xyz_hand", frame_A=plant.world_frame(), frame_B=hand_frame(plant)
    )
    controller = AddTaskSpaceController(
        builder,
        plant=plant,
        arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
        hand_joints=[plant.GetJointByName(j) for j in HAND_JOINTS],
        tasks=[task],
    )
    cmd = builder.AddSystem(ConstantVectorSource(command))
    act = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(cmd.get_output_port(), controller.get_task_command_input_port("xyz_hand"))
    builder.Connect(act.get_output_port(), controller.get_activation_input_port("xyz_hand"))
    diagram = builder.Build()
    return diagram, plant, task


def test_tracking_constant_task_velocity_on_test_arm():
    command = np.array([0.1, -0.05, 0.08])
    diagram, plant, task = _tracking_diagram(command)
    simulator = Simulator(diagram)
    pc = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(
        pc, plant.GetModelInstanceByName("test_arm"), [0.3, 0.5, 0.9, 0.2, 0.6, 0.1, 0.3, 0.3]
    )
    simulator.AdvanceTo(0.5)
    ydot = task.CalcYdot(plant, pc)
    assert np.linalg.norm(ydot - command) < 0.05 * np.linalg.norm(command)


def test_a_fast_free_body_is_followed_at_the_followed_speeds():
    """Above the followed speeds the tasks see the box's twist scaled down to them (the
    accelerations are those of a controller that follows everything, at the scaled state);
    below them nothing changes."""
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(11)
    capped = _controller(plant, box, TaskSpaceControllerConfig(
        followed_angular_speed=3.0, followed_linear_speed=1.0))
    free = _controller(plant, box, TaskSpaceControllerConfig(  # follows everything
        followed_angular_speed=math.inf, followed_linear_speed=math.inf))
    commands, activations = _random_inputs(capped, rng)
    start = plant.num_positions() + box.floating_velocities_start_in_v()

    def accelerations(controller, x):
        context = controller.CreateDefaultContext()
        _fix_inputs(controller, context, x, commands, activations)
        return controller.CalcDesiredAcceleration(context)

    for w, u, scale in ((10.0, 2.0, 0.3), (1.5, 4.0, 0.25), (2.0, 0.5, 1.0)):
        x = random_state(plant, rng)
        x[start : start + 3] *= w / np.linalg.norm(x[start : start + 3])
        x[start + 3 : start + 6] *= u / np.linalg.norm(x[start + 3 : start + 6])
        x_seen = x.copy()
        x_seen[start : start + 6] *= scale
        expected = accelerations(free, x_seen)
        np.testing.assert_allclose(accelerations(capped, x), expected, rtol=1e-10,
                                   atol=1e-10 * np.abs(expected).max())
        if scale < 1.0:  # the fast box does change what the tasks do
            assert np.abs(accelerations(free, x) - expected).max() > 1e-3 * np.abs(expected).max()
        else:
            np.testing.assert_array_equal(accelerations(capped, x), accelerations(free, x))


# --------------------------------------------------------------------------------------------
# Bad input.


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"task_gain": 0.0}, r"task_gain: expected a finite number > 0"),
        ({"regularization": -1.0}, r"regularization: expected a finite number > 0"),
        ({"regularization": float("nan")}, r"regularization: expected a finite number > 0"),
        ({"null_space_regularization": 0}, r"null_space_regularization: expected a finite"),
        (
            {"null_space_regularization": 1e-2},
            r"null_space_regularization: expected a value <= regularization",
        ),
        ({"joint_damping": -1.0}, r"joint_damping: expected a finite number >= 0"),
        ({"joint_limit_gain": float("inf")}, r"joint_limit_gain: expected a finite number >= 0"),
        ({"joint_limit_margin": 0.0}, r"joint_limit_margin: expected a finite number > 0"),
        ({"hand_joint_inertia": "big"}, r"hand_joint_inertia: expected a finite number > 0"),
        ({"joint_velocity_gain": -1.0}, r"joint_velocity_gain: expected a finite number >= 0"),
        ({"joint_velocity_limit_scale": 0.0},
         r"joint_velocity_limit_scale: expected a finite number > 0"),
        ({"followed_angular_speed": 0.0},
         r"followed_angular_speed: expected a number > 0 \(or inf\)"),
        ({"followed_linear_speed": float("nan")},
         r"followed_linear_speed: expected a number > 0 \(or inf\)"),
        ({"blending": "linear"}, r"blending: expected one of \('rcs', 'paper'\)"),
        ({"task_gains": {"xyz_hand_object": -2.0}}, r"task_gains\['xyz_hand_object'\]"),
        ({"task_gains": [1.0]}, r"task_gains: expected a mapping"),
    ],
)
def test_config_validation(changes, message):
    config = dataclasses.replace(TaskSpaceControllerConfig(), **changes)
    with pytest.raises(ValueError, match="TaskSpaceControllerConfig." + message):
        config.validate()


def test_constructor_rejects_bad_arguments():
    plant, _, box = make_test_plant()
    other, _, _ = make_test_plant()
    arm = [plant.GetJointByName(j) for j in ARM_JOINTS]
    tasks = _tasks(plant, box)
    with pytest.raises(ValueError, match="task_gains: unknown task"):
        TaskSpaceInverseDynamics(
            plant,
            arm_joints=arm,
            tasks=tasks,
            config=TaskSpaceControllerConfig(task_gains={"nope": 1.0}),
        )
    with pytest.raises(ValueError, match="tasks: expected distinct names"):
        TaskSpaceInverseDynamics(plant, arm_joints=arm, tasks=[tasks[0], tasks[0]])
    with pytest.raises(ValueError, match="tasks: expected TaskCoordinate objects"):
        TaskSpaceInverseDynamics(plant, arm_joints=arm, tasks=["xyz"])
    with pytest.raises(ValueError, match="arm_joints: expected joints of the plant"):
        TaskSpaceInverseDynamics(plant, arm_joints=[other.GetJointByName("j1")], tasks=tasks)
    with pytest.raises(ValueError, match="hand_joints: expected single-DoF joints"):
        TaskSpaceInverseDynamics(
            plant, arm_joints=arm, hand_joints=[plant.GetJointByName("box")], tasks=tasks
        )
    with pytest.raises(ValueError, match="arm_joints: a joint is listed twice"):
        TaskSpaceInverseDynamics(plant, arm_joints=arm + arm[:1], tasks=tasks)
    with pytest.raises(ValueError, match="arm_joints: expected at least one joint"):
        TaskSpaceInverseDynamics(plant, arm_joints=[], tasks=tasks)
    with pytest.raises(ValueError, match="config: expected a TaskSpaceControllerConfig"):
        TaskSpaceInverseDynamics(plant, arm_joints=arm, tasks=tasks, config={"task_gain": 1})
    with pytest.raises(ValueError, match="plant: expected a finalized MultibodyPlant"):
        TaskSpaceInverseDynamics(type(plant)(0.0), arm_joints=arm, tasks=tasks)
    controller = TaskSpaceInverseDynamics(plant, arm_joints=arm, tasks=tasks)
    with pytest.raises(ValueError, match="unknown task 'nope'"):
        controller.get_task_command_input_port("nope")


def test_joint_without_actuator_is_rejected():
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(
        """<?xml version="1.0"?><robot name="r"><link name="a"/>
        <link name="b"><inertial><mass value="1"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="free_spin" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1"/></joint></robot>""",
        "urdf",
    )
    plant.Finalize()
    with pytest.raises(ValueError, match="arm_joints: joint 'free_spin' has no actuator"):
        TaskSpaceInverseDynamics(plant, arm_joints=[plant.GetJointByName("free_spin")], tasks=[])


def test_runtime_inputs_are_validated():
    plant, _, box = make_test_plant()
    controller = _controller(plant, box)
    controller.set_name("ctrl")
    context = controller.CreateDefaultContext()
    x = random_state(plant, np.random.default_rng(61))
    commands = {t.name: np.zeros(t.num_ydot) for t in controller.tasks}
    activations = {t.name: 0.5 for t in controller.tasks}
    _fix_inputs(controller, context, x, commands, activations)
    controller.get_activation_input_port("fingers").FixValue(context, [1.5])
    with pytest.raises(ValueError, match=r"'ctrl' .* input 'fingers.activation' must be in"):
        controller.get_actuation_output_port().Eval(context)
    controller.get_activation_input_port("fingers").FixValue(context, [0.5])
    controller.get_task_command_input_port("hand_rotation").FixValue(context, [0.0, np.nan, 0])
    with pytest.raises(ValueError, match=r"input 'hand_rotation.task_command' must be finite"):
        controller.get_actuation_output_port().Eval(context)
    controller.get_task_command_input_port("hand_rotation").FixValue(context, np.zeros(3))
    bad = x.copy()
    bad[0] = np.inf
    controller.get_plant_state_input_port().FixValue(context, bad)
    with pytest.raises(SimulationDivergedError, match="'ctrl': the plant_state input is not"):
        controller.get_actuation_output_port().Eval(context)
    with pytest.raises(Exception, match="size"):
        controller.get_task_command_input_port("fingers").FixValue(context, np.zeros(5))


def test_builder_checks_port_sizes():
    builder, plant, _, box = make_test_diagram_plant()
    wrong = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    weight = builder.AddSystem(ConstantVectorSource([1.0]))
    with pytest.raises(ValueError, match=r"task_commands\['xyz_hand_object'\]: the command"):
        AddTaskSpaceController(
            builder,
            plant=plant,
            arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
            tasks=_tasks(plant, box)[:1],
            task_commands={"xyz_hand_object": (wrong.get_output_port(), weight.get_output_port())},
        )


def test_builder_wires_plant_and_commands():
    builder, plant, _, box = make_test_diagram_plant()
    cmd = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    weight = builder.AddSystem(ConstantVectorSource([0.0]))
    controller = AddTaskSpaceController(
        builder,
        plant=plant,
        arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
        hand_joints=[plant.GetJointByName(j) for j in HAND_JOINTS],
        tasks=_tasks(plant, box)[:1],
        task_commands={"xyz_hand_object": (cmd.get_output_port(), weight.get_output_port())},
        name="tsid",
    )
    diagram = builder.Build()
    assert controller.get_name() == "tsid"
    context = diagram.CreateDefaultContext()
    # With every input connected the torque evaluates; at rest with no active task and every
    # joint outside its limit zone it is gravity compensation (the plant's inverse dynamics).
    pc = plant.GetMyMutableContextFromRoot(context)
    for j in HAND_JOINTS:
        plant.GetJointByName(j).set_angle(pc, 0.7)
    u = controller.get_actuation_output_port().Eval(controller.GetMyContextFromRoot(context))
    B = plant.MakeActuationMatrix()
    np.testing.assert_allclose(
        u, B.T @ -plant.CalcGravityGeneralizedForces(pc), rtol=1e-10, atol=1e-12
    )


def test_couplings_are_validated():
    plant, _, box = make_test_plant()
    arm = [plant.GetJointByName(j) for j in ARM_JOINTS]
    f1, f2 = (plant.GetJointByName(j) for j in HAND_JOINTS)
    tasks = _tasks(plant, box)[:1]
    cases = [
        ([(f2, f1, 1.0)], [f1, f2], r"follower joint 'f2' is controlled or coupled twice"),
        ([(f2, f1, 1.0), (f2, f1, 0.5)], [f1], r"follower joint 'f2' is controlled or coupled"),
        ([(f2, plant.GetJointByName("j1"), 1.0)], [f1], None),
        ([(f2, f1, float("nan"))], [f1], r"the ratio of 'f2' must be finite"),
        ([(f2, f1)], [f1], r"expected \(follower joint, leader joint, ratio\) triples"),
        ([(plant.GetJointByName("box"), f1, 1.0)], [f1], r"expected single-DoF joints"),
    ]
    for couplings, hand, message in cases:
        if message is None:  # a leader that is an arm joint is allowed
            TaskSpaceInverseDynamics(
                plant, arm_joints=arm, hand_joints=hand, couplings=couplings, tasks=tasks
            )
            continue
        with pytest.raises(ValueError, match="TaskSpaceInverseDynamics.couplings: " + message):
            TaskSpaceInverseDynamics(
                plant, arm_joints=arm, hand_joints=hand, couplings=couplings, tasks=tasks
            )
    with pytest.raises(ValueError, match=r"leader joint 'f1' is not a controlled joint"):
        TaskSpaceInverseDynamics(plant, arm_joints=arm, couplings=[(f2, f1, 1.0)], tasks=tasks)


def test_coupled_follower_moves_task_jacobian_and_torque():
    # With f2 coupled to f1 (ratio -0.5) and only f1 controlled, a finger task on f1 and f2
    # sees f2's column through the coupling, and f1's torque carries f2's gravity load.
    plant, _, box = make_test_plant()
    arm = [plant.GetJointByName(j) for j in ARM_JOINTS]
    f1, f2 = (plant.GetJointByName(j) for j in HAND_JOINTS)
    task = JointPositions(plant, name="both", joints=[f1, f2])
    controller = TaskSpaceInverseDynamics(
        plant, arm_joints=arm, hand_joints=[f1], couplings=[(f2, f1, -0.5)], tasks=[task]
    )
    context = controller.CreateDefaultContext()
    x = random_state(plant, np.random.default_rng(71), speed=0.0)
    x[f1.position_start()] = 0.7
    x[f2.position_start()] = 0.7
    controller.get_plant_state_input_port().FixValue(context, x)
    controller.get_task_command_input_port("both").FixValue(context, [0.0, 0.0])
    controller.get_activation_input_port("both").FixValue(context, [0.0])
    pc = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(pc, x)
    tau_g = plant.CalcGravityGeneralizedForces(pc)
    u = _commanded_torque(controller, context)
    f1_u = plant.get_joint_actuator(plant.GetJointActuatorIndices()[6]).input_start()
    np.testing.assert_allclose(
        u[f1_u], -tau_g[f1.velocity_start()] + 0.5 * tau_g[f2.velocity_start()], rtol=1e-10
    )
    # Command f1 at 1 rad/s and f2 at -0.5 rad/s (consistent with the coupling): the desired
    # acceleration of f1 is the same as for a task on f1 alone.
    controller.get_task_command_input_port("both").FixValue(context, [1.0, -0.5])
    controller.get_activation_input_port("both").FixValue(context, [1.0])
    vdot = controller.CalcDesiredAcceleration(context)
    k = controller.config.task_gain
    np.testing.assert_allclose(vdot[-1], k * 1.0, rtol=1e-3)


def test_blending_weights_reject_unknown_law():
    from drake_hds.control import blending_weights

    with pytest.raises(ValueError, match="blending: expected one of"):
        blending_weights(np.ones(2), np.ones(2), 1e-4, "linear")
    np.testing.assert_allclose(
        blending_weights(np.array([0.0, 0.5, 1.0]), np.ones(3), 1e-4, "rcs"),
        [0.0, 0.5 * (1e-6) ** 0.5 + 0.5e-4, 1.0 + 1e-4],
        rtol=1e-12,
    )
