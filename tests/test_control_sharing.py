"""Equivalent task coordinates (same EquivalenceKey) share one evaluation of J and Jdot v in
the controller; the torques must be those of a controller that evaluates every task itself.

The reference controller gets the same coordinates as instances of trivial subclasses, whose
key is None (never shared), so it evaluates each task on its own.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_control_models import ARM_JOINTS, HAND_JOINTS, hand_frame, make_test_plant, random_state

from drake_hds.control import (
    MergedTaskSpaceInverseDynamics,
    TaskSpaceControllerConfig,
    TaskSpaceInverseDynamics,
)
from drake_hds.errors import SimulationDivergedError
from drake_hds.primitives.task_coordinates import (
    HeightAboveTable,
    JointPositions,
    RelativeOrientation,
    RelativePosition,
    TaskKinematics,
)


class _UnsharedPosition(RelativePosition):
    pass


class _UnsharedOrientation(RelativeOrientation):
    pass


class _UnsharedJoints(JointPositions):
    pass


class _UnsharedHeight(HeightAboveTable):
    pass


CORNERS = [[0.02, 0.075, -0.11], [-0.02, -0.075, -0.11]]


def _tasks(plant, box, shared: bool):
    H = hand_frame(plant)
    A = box.body_frame()
    fingers = [plant.GetJointByName(j) for j in HAND_JOINTS]
    position = RelativePosition if shared else _UnsharedPosition
    orientation = RelativeOrientation if shared else _UnsharedOrientation
    joints = JointPositions if shared else _UnsharedJoints
    height = HeightAboveTable if shared else _UnsharedHeight
    return [
        position(plant, name="pre_grasp", frame_A=A, frame_B=H),
        orientation(plant, name="pre_grasp_rotation", frame_A=A, frame_B=H),
        joints(plant, name="open", joints=fingers),
        position(plant, name="grasp", frame_A=A, frame_B=H),
        position(plant, name="tip", frame_A=A, frame_B=H, p_BQ_B=[0.0, 0.0, 0.1]),
        joints(plant, name="close", joints=fingers),
        orientation(plant, name="grasp_rotation", frame_A=A, frame_B=H),
        height(plant, name="lift", body=box, table_top_height=0.3, p_BQ_B=CORNERS),
        height(plant, name="place", body=box, table_top_height=0.3, p_BQ_B=CORNERS),
    ]


#: Bounded followed speeds, so that a fast box takes the path that scales its twist.
FOLLOWED = {"followed_angular_speed": 3.0, "followed_linear_speed": 1.0}


def _controller(plant, tasks):
    return TaskSpaceInverseDynamics(
        plant,
        arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
        hand_joints=[plant.GetJointByName(j) for j in HAND_JOINTS],
        tasks=tasks,
        config=TaskSpaceControllerConfig(task_gains={"grasp": 7.0}, **FOLLOWED),
    )


def test_equivalence_keys():
    plant, _, box = make_test_plant()
    shared = {t.name: t.EquivalenceKey() for t in _tasks(plant, box, shared=True)}
    assert shared["pre_grasp"] == shared["grasp"]
    assert shared["pre_grasp"] != shared["tip"]
    assert shared["pre_grasp_rotation"] == shared["grasp_rotation"]
    assert shared["open"] == shared["close"]
    assert shared["lift"] == shared["place"]
    assert len({shared[n] for n in ("pre_grasp", "pre_grasp_rotation", "open", "lift")}) == 4
    other = HeightAboveTable(
        plant, name="h", body=box, table_top_height=0.31, p_BQ_B=CORNERS
    ).EquivalenceKey()
    assert other != shared["lift"]
    assert all(t.EquivalenceKey() is None for t in _tasks(plant, box, shared=False))


@pytest.mark.parametrize("seed", range(3))
def test_shared_evaluations_give_the_torques_of_separate_ones(seed):
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    controllers = [_controller(plant, _tasks(plant, box, shared)) for shared in (True, False)]
    x = random_state(plant, rng)
    commands = {t.name: rng.normal(size=t.num_ydot) for t in controllers[0].tasks}
    activations = {t.name: float(rng.uniform(0.05, 1.0)) for t in controllers[0].tasks}
    torques = []
    for controller in controllers:
        context = controller.CreateDefaultContext()
        controller.get_plant_state_input_port().FixValue(context, x)
        for task in controller.tasks:
            controller.get_task_command_input_port(task.name).FixValue(
                context, commands[task.name]
            )
            controller.get_activation_input_port(task.name).FixValue(
                context, [activations[task.name]]
            )
        torques.append(
            controller.get_actuation_output_port().Eval(context)
            + controller.get_saturation_output_port().Eval(context)
        )
    scale = np.abs(torques[1]).max()
    np.testing.assert_allclose(torques[0], torques[1], rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("seed", range(3))
def test_merged_rows_on_task_kinematics_give_the_torques_of_one_block_per_task(seed):
    """MergedTaskSpaceInverseDynamics reads J and Jdot v from a TaskKinematics and merges the
    rows of tasks on one coordinate (W = sum w, T = sum w t / W): the same torques as the
    controller with one row block per task, for activations from 0 to 1. Two tasks come
    from one primitive's command, the others one each."""
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    tasks = _tasks(plant, box, shared=True)
    kinematics = TaskKinematics(plant, tasks)
    assert len(kinematics.coordinates) == 5  # pre_grasp, rotation, joints, tip, height
    merged = MergedTaskSpaceInverseDynamics(
        plant,
        kinematics=kinematics,
        arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
        hand_joints=[plant.GetJointByName(j) for j in HAND_JOINTS],
        primitives=[("first", tasks[:2]), *((t.name, [t]) for t in tasks[2:])],
        config=TaskSpaceControllerConfig(task_gains={"grasp": 7.0}, **FOLLOWED),
    )
    reference = _controller(plant, _tasks(plant, box, shared=False))
    x = random_state(plant, rng)
    # The box turns faster than the followed speed, so both see it scaled down; the merged
    # controller then evaluates Jdot v itself.
    start = plant.num_positions() + box.floating_velocities_start_in_v()
    x[start : start + 3] *= 10.0 / np.linalg.norm(x[start : start + 3])
    commands = [rng.normal(size=t.num_ydot) for t in tasks]
    activations = rng.uniform(0.0, 1.0, size=len(tasks))
    activations[[0, 4]] = [0.0, 1.0]

    k_context = kinematics.CreateDefaultContext()
    kinematics.get_plant_state_input_port().FixValue(k_context, x)
    context = merged.CreateDefaultContext()
    merged.get_plant_state_input_port().FixValue(context, x)
    merged.get_task_jacobians_input_port().FixValue(
        context, kinematics.get_jacobians_output_port().Eval(k_context)
    )
    activations[1] = activations[0]  # one primitive, one activation
    merged.get_command_input_port("first").FixValue(
        context, np.concatenate([*commands[:2], [activations[0]]]))
    for task, command, a in zip(tasks[2:], commands[2:], activations[2:], strict=True):
        merged.get_command_input_port(task.name).FixValue(context, np.append(command, a))

    r_context = reference.CreateDefaultContext()
    reference.get_plant_state_input_port().FixValue(r_context, x)
    for task, command, a in zip(reference.tasks, commands, activations, strict=True):
        reference.get_task_command_input_port(task.name).FixValue(r_context, command)
        reference.get_activation_input_port(task.name).FixValue(r_context, [a])
    torques = [
        c.get_actuation_output_port().Eval(ctx) + c.get_saturation_output_port().Eval(ctx)
        for c, ctx in ((merged, context), (reference, r_context))
    ]
    scale = np.abs(torques[1]).max()
    np.testing.assert_allclose(torques[0], torques[1], rtol=0, atol=1e-10 * scale)

    # The kinematics' task states are each coordinate's [y; J v].
    states = kinematics.get_task_states_output_port().Eval(k_context)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_context, x)
    for task in tasks:
        k = kinematics.coordinate_index(task.name)
        expected = np.concatenate([
            task.CalcY(plant, plant_context), task.CalcYdot(plant, plant_context)
        ])
        np.testing.assert_allclose(states[kinematics.task_state_slice(k)], expected,
                                   rtol=0, atol=1e-12)


def test_merged_controller_names_the_task_whose_command_is_not_finite():
    plant, _, box = make_test_plant()
    tasks = _tasks(plant, box, shared=True)
    kinematics = TaskKinematics(plant, tasks)
    merged = MergedTaskSpaceInverseDynamics(
        plant, kinematics=kinematics,
        arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
        hand_joints=[plant.GetJointByName(j) for j in HAND_JOINTS],
        primitives=[(t.name, [t]) for t in tasks],
    )
    context = merged.CreateDefaultContext()
    x = random_state(plant, np.random.default_rng(0))
    k_context = kinematics.CreateDefaultContext()
    kinematics.get_plant_state_input_port().FixValue(k_context, x)
    merged.get_plant_state_input_port().FixValue(context, x)
    merged.get_task_jacobians_input_port().FixValue(
        context, kinematics.get_jacobians_output_port().Eval(k_context)
    )
    for task in tasks:
        command = np.append(np.zeros(task.num_ydot), 0.5)
        if task.name == "open":
            command[0] = np.nan
        merged.get_command_input_port(task.name).FixValue(context, command)
    with pytest.raises(SimulationDivergedError, match=r"primitive\(s\) \['open'\]"):
        merged.get_actuation_output_port().Eval(context)
