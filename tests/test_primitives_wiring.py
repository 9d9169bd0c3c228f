"""Task-state wiring and caching of the MPs: direct [y; ydot] from a task coordinate system,
commands that stay correct while only the state or the time changes.

Expected values are computed from the plant state and the attractor law directly, not from
the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer
from test_control_models import make_test_diagram_plant, random_state

from drake_hds.primitives import (
    DmpPrimitive,
    LinearAttractorConfig,
    LinearAttractorPrimitive,
    PredictionConfig,
    connect_task_state,
    fit_dmp,
)
from drake_hds.primitives.task_coordinates import JointPositions, TaskCoordinateSystem

GAIN, MAX_SPEED = 2.0, 0.3


def _attractor(goal):
    return LinearAttractorPrimitive(
        LinearAttractorConfig(
            name="joints",
            goal=list(goal),
            gain=GAIN,
            max_speed=MAX_SPEED,
            goal_range=0.6,
            prediction=PredictionConfig(time_constant=0.02, error_scale=0.02),
        )
    )


def _expected_command(goal, y):
    v = GAIN * (np.asarray(goal) - y)
    speed = math.sqrt(v @ v)
    return v * min(1.0, MAX_SPEED / speed)


def _joint_diagram(primitive_factory):
    """Plant, a JointPositions coordinate on two arm joints, and an MP wired to it."""
    builder, plant, arm, _ = make_test_diagram_plant()
    joints = [plant.GetJointByName(name) for name in ("j1", "j2")]
    coordinate = JointPositions(plant, name="joints", joints=joints)
    system = builder.AddSystem(TaskCoordinateSystem(plant, coordinate))
    builder.Connect(plant.get_state_output_port(), system.get_plant_state_input_port())
    mp = builder.AddSystem(primitive_factory())
    added = connect_task_state(
        builder,
        y=system.get_y_output_port(),
        ydot=system.get_ydot_output_port(),
        primitive=mp,
    )
    source = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(source.get_output_port(), mp.get_activation_input_port())
    diagram = builder.Build()
    return diagram, plant, joints, system, mp, added


def test_task_state_output_is_y_and_ydot_of_the_plant_state():
    diagram, plant, joints, system, _, _ = _joint_diagram(lambda: _attractor([0.1, -0.2]))
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    x = random_state(plant, np.random.default_rng(3))
    plant.SetPositionsAndVelocities(plant_context, x)
    nq = plant.num_positions()
    q_index = [j.position_start() for j in joints]
    v_index = [j.velocity_start() for j in joints]
    expected = np.concatenate([x[:nq][q_index], x[nq:][v_index]])
    system_context = system.GetMyContextFromRoot(context)
    np.testing.assert_allclose(
        system.get_task_state_output_port().Eval(system_context), expected, rtol=0, atol=0
    )
    np.testing.assert_allclose(
        system.get_y_output_port().Eval(system_context), expected[:2], rtol=0, atol=0
    )
    np.testing.assert_allclose(
        system.get_ydot_output_port().Eval(system_context), expected[2:], rtol=0, atol=0
    )


def test_connect_task_state_uses_the_coordinate_output_without_a_multiplexer():
    diagram, plant, _, system, mp, added = _joint_diagram(lambda: _attractor([0.1, -0.2]))
    assert added is None
    assert not any(isinstance(s, Multiplexer) for s in diagram.GetSystems())
    context = diagram.CreateDefaultContext()
    plant.SetPositionsAndVelocities(
        plant.GetMyMutableContextFromRoot(context),
        random_state(plant, np.random.default_rng(4)),
    )
    np.testing.assert_allclose(
        mp.get_task_state_input_port().Eval(mp.GetMyContextFromRoot(context)),
        system.get_task_state_output_port().Eval(system.GetMyContextFromRoot(context)),
        rtol=0,
        atol=0,
    )


def test_connect_task_state_stacks_other_ports_with_a_multiplexer():
    builder = DiagramBuilder()
    mp = builder.AddSystem(_attractor([0.1, -0.2]))
    y = builder.AddSystem(ConstantVectorSource([0.3, 0.4]))
    ydot = builder.AddSystem(ConstantVectorSource([-1.0, 2.0]))
    added = connect_task_state(
        builder, y=y.get_output_port(), ydot=ydot.get_output_port(), primitive=mp
    )
    assert isinstance(added, Multiplexer)
    builder.ExportInput(mp.get_activation_input_port(), "activation")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    np.testing.assert_allclose(
        mp.get_task_state_input_port().Eval(mp.GetMyContextFromRoot(context)),
        [0.3, 0.4, -1.0, 2.0],
        rtol=0,
        atol=0,
    )


def test_attractor_command_follows_the_plant_state_not_the_mp_state():
    goal = [0.1, -0.2]
    diagram, plant, joints, _, mp, _ = _joint_diagram(lambda: _attractor(goal))
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    mp_context = mp.GetMyMutableContextFromRoot(context)
    rng = np.random.default_rng(5)
    q_index = [j.position_start() for j in joints]
    for _ in range(3):
        x = random_state(plant, rng)
        plant.SetPositionsAndVelocities(plant_context, x)
        y = x[q_index]
        # A changed MP state (y_hat) and time must leave the command as it is.
        for k in range(2):
            mp_context.SetContinuousState(rng.normal(size=2))
            context.SetTime(0.01 * k)
            np.testing.assert_allclose(
                mp.get_task_command_output_port().Eval(mp_context),
                _expected_command(goal, y),
                rtol=1e-14,
                atol=1e-15,
            )


def test_dmp_command_follows_its_state():
    times = np.linspace(0.0, 1.0, 50)
    demo = np.stack([0.2 * times**2, -0.1 * times], axis=1)
    config = fit_dmp(times, demo, num_basis=10, name="joints")
    diagram, _, _, _, mp, _ = _joint_diagram(lambda: DmpPrimitive(config))
    context = diagram.CreateDefaultContext()
    mp_context = mp.GetMyMutableContextFromRoot(context)
    n = 2
    rng = np.random.default_rng(6)
    for _ in range(3):
        x = rng.normal(size=3 * n + 1)
        mp_context.SetContinuousState(x)
        # ydot_des = z / tau, with z at [n + 1, 2 n + 1) of [y_hat; x; z; y0].
        np.testing.assert_allclose(
            mp.get_task_command_output_port().Eval(mp_context),
            x[n + 1 : 2 * n + 1] / config.duration,
            rtol=1e-15,
            atol=0,
        )


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_task_state_output_rejects_nonfinite_plant_state(bad):
    from drake_hds.errors import SimulationDivergedError

    diagram, plant, _, system, _, _ = _joint_diagram(lambda: _attractor([0.1, -0.2]))
    context = system.CreateDefaultContext()
    x = np.zeros(plant.num_positions() + plant.num_velocities())
    x[0] = bad
    system.get_plant_state_input_port().FixValue(context, x)
    with pytest.raises(SimulationDivergedError, match="plant_state input is not finite"):
        system.get_task_state_output_port().Eval(context)
