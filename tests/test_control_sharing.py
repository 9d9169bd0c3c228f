"""Equivalent task coordinates (same EquivalenceKey) share one evaluation of J and Jdot v in
the controller; the torques must be those of a controller that evaluates every task itself.

The reference controller gets the same coordinates as instances of trivial subclasses, whose
key is None (never shared), so it evaluates each task on its own.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_control_models import ARM_JOINTS, HAND_JOINTS, hand_frame, make_test_plant, random_state

from drake_hds.control import TaskSpaceControllerConfig, TaskSpaceInverseDynamics
from drake_hds.primitives.task_coordinates import (
    HeightAboveTable,
    JointPositions,
    RelativeOrientation,
    RelativePosition,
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


def _controller(plant, tasks):
    return TaskSpaceInverseDynamics(
        plant,
        arm_joints=[plant.GetJointByName(j) for j in ARM_JOINTS],
        hand_joints=[plant.GetJointByName(j) for j in HAND_JOINTS],
        tasks=tasks,
        config=TaskSpaceControllerConfig(task_gains={"grasp": 7.0}),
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
