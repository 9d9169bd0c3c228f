"""The discrete DMP: reproduction of a demonstration, a new goal, and the MP interface.

The DMP drives a kinematic plant (a Drake Integrator, y' = ydot_des); its command depends on its
own state only, so the loop through the task_state input is not algebraic.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, VectorLogSink

from drake_hds.primitives import DmpConfig, DmpPrimitive, connect_task_state, fit_dmp

DURATION = 1.5
TIMES = np.linspace(0.0, DURATION, 601)
_S = TIMES / DURATION
# A reach with an overshoot-and-return wiggle: not a plain spring response.
DEMO = (
    0.2
    + 0.5 * (10 * _S**3 - 15 * _S**4 + 6 * _S**5)
    + 0.15 * np.sin(np.pi * _S) ** 2 * np.sin(2 * np.pi * _S)
)


def simulate(config, *, y0, t_final, activation=1.0, goal=None):
    builder = DiagramBuilder()
    dmp = builder.AddSystem(DmpPrimitive(config))
    n = dmp.num_y
    plant = builder.AddSystem(Integrator(n))
    source = builder.AddSystem(ConstantVectorSource([activation]))
    builder.Connect(source.get_output_port(), dmp.get_activation_input_port())
    builder.Connect(dmp.get_task_command_output_port(), plant.get_input_port())
    connect_task_state(
        builder, y=plant.get_output_port(), ydot=dmp.get_task_command_output_port(), primitive=dmp
    )
    logs = {}
    for name, port in [
        ("y", plant.get_output_port()),
        ("g", dmp.get_goal_distance_output_port()),
        ("p", dmp.get_prediction_error_output_port()),
    ]:
        logs[name] = builder.AddSystem(VectorLogSink(port.size(), publish_period=0.0025))
        builder.Connect(port, logs[name].get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    context = simulator.get_mutable_context()
    plant.set_integral_value(plant.GetMyMutableContextFromRoot(context), np.atleast_1d(y0))
    if goal is not None:
        dmp.SetGoal(dmp.GetMyMutableContextFromRoot(context), goal)
    simulator.AdvanceTo(t_final)
    out = {}
    for name, log in logs.items():
        data = log.FindLog(context)
        out[name] = (data.sample_times(), data.data())
    return out


def test_dmp_reproduces_demonstration_within_one_percent_of_amplitude():
    config = fit_dmp(TIMES, DEMO, num_basis=30)
    out = simulate(config, y0=DEMO[0], t_final=DURATION)
    t, y = out["y"]
    reproduced = np.interp(TIMES, t, y[0])
    amplitude = DEMO.max() - DEMO.min()
    error = np.max(np.abs(reproduced - DEMO)) / amplitude
    assert error < 0.01, error


def test_dmp_reaches_a_new_goal_with_the_demonstrated_shape_scaled():
    config = fit_dmp(TIMES, DEMO, num_basis=30)
    new_goal = 1.2  # amplitude 1.0 instead of 0.5
    out = simulate(config, y0=DEMO[0], t_final=3.0 * DURATION, goal=[new_goal])
    t, y = out["y"]
    np.testing.assert_allclose(y[0, -1], new_goal, atol=1e-3)
    # Amplitude scaling of f: the path is the demonstration scaled about the start by 2.
    expected = DEMO[0] + 2.0 * (DEMO - DEMO[0])
    reproduced = np.interp(TIMES, t, y[0])
    assert np.max(np.abs(reproduced - expected)) / (1.2 - 0.2) < 0.01
    g = out["g"][1][0]
    assert np.all((g >= 0) & (g <= 1))
    assert g[0] == pytest.approx(1.0)
    assert g[-1] < 1e-3
    p = out["p"][1][0]
    assert np.all((p >= 0) & (p <= 1)) and np.max(p) < 0.05


def test_dmp_two_dimensions_fit_independently():
    # Discrete DMPs start at rest, so the second demonstration does too.
    second = 0.3 - 0.2 * (10 * _S**3 - 15 * _S**4 + 6 * _S**5) + 0.05 * np.sin(2 * np.pi * _S) ** 2
    demo = np.stack([DEMO, second], axis=1)
    config = fit_dmp(TIMES, demo, num_basis=30)
    assert len(config.weights) == 2 and len(config.weights[0]) == 30
    out = simulate(config, y0=demo[0], t_final=DURATION)
    t, y = out["y"]
    for d in range(2):
        reproduced = np.interp(TIMES, t, y[d])
        amplitude = np.ptp(demo[:, d])
        assert np.max(np.abs(reproduced - demo[:, d])) / amplitude < 0.01


def test_dmp_with_zero_activation_commands_nothing_and_holds_its_phase():
    config = fit_dmp(TIMES, DEMO, num_basis=30)
    out = simulate(config, y0=DEMO[0], t_final=1.0, activation=0.0)
    np.testing.assert_allclose(out["y"][1][0], DEMO[0], atol=1e-12)
    np.testing.assert_allclose(out["g"][1][0], 1.0)  # the phase x stays at 1


def test_dmp_derivatives_match_the_transformation_and_canonical_systems():
    config = DmpConfig(
        goal=[1.0, -0.5],
        duration=2.0,
        weights=[[3.0, -1.0, 2.0], [0.5, 0.0, -4.0]],
        demo_start=[0.0, 0.0],
        demo_goal=[0.5, 0.0],  # second dimension: zero amplitude, not scaled
    )
    dmp = DmpPrimitive(config)
    context = dmp.CreateDefaultContext()
    y = np.array([0.2, -0.1])
    ydot = np.array([0.3, 0.0])
    x, z, y0 = 0.6, np.array([0.4, -0.2]), np.array([0.1, 0.05])
    y_hat = np.array([0.21, -0.1])
    context.SetContinuousState(np.concatenate([y_hat, [x], z, y0]))
    dmp.get_activation_input_port().FixValue(context, [0.5])
    dmp.get_task_state_input_port().FixValue(context, np.concatenate([y, ydot]))
    # Independent evaluation of the basis: centres exp(-4 i / 2), widths 1 / spacing^2.
    c = np.exp(-4.0 * np.array([0.0, 0.5, 1.0]))
    h = 1.0 / np.array([c[0] - c[1], c[1] - c[2], c[1] - c[2]]) ** 2
    psi = np.exp(-h * (x - c) ** 2)
    W = np.array(config.weights)
    scale = np.array([(1.0 - 0.1) / 0.5, 1.0])
    f = W @ psi / psi.sum() * x * scale
    zdot = 0.5 * (25.0 * (6.25 * (np.array([1.0, -0.5]) - y) - z) + f) / 2.0
    xdot = -0.5 * 4.0 * x / 2.0
    ydot_des = z / 2.0
    yhat_dot = 0.5 * ydot_des + 0.5 * ydot + (y - y_hat) / 0.05
    np.testing.assert_allclose(
        dmp.EvalTimeDerivatives(context).CopyToVector(),
        np.concatenate([yhat_dot, [xdot], zdot, [0.0, 0.0]]),
        rtol=1e-12,
    )
    np.testing.assert_allclose(dmp.get_task_command_output_port().Eval(context), ydot_des)
    np.testing.assert_allclose(
        dmp.get_goal_distance_output_port().Eval(context),
        [max(np.linalg.norm(np.array([1.0, -0.5]) - y), x)],
    )
    # The command depends on the DMP state only.
    task = dmp.get_task_state_input_port().get_index()
    assert not dmp.HasDirectFeedthrough(task, dmp.get_task_command_output_port().get_index())


@pytest.mark.parametrize(
    "overrides, message",
    [
        (dict(duration=0.0), r"DmpConfig.duration: expected a finite number > 0"),
        (dict(alpha_z=-1.0), r"DmpConfig.alpha_z: expected a finite number > 0"),
        (dict(alpha_x=float("inf")), r"DmpConfig.alpha_x: expected a finite number > 0"),
        (dict(weights=[]), r"DmpConfig.weights: expected a non-empty list of lists"),
        (dict(weights=[[1.0, 2.0], [1.0, 2.0]]), r"DmpConfig.weights: expected 1 rows"),
        (dict(demo_start=[0.0, 1.0]), r"DmpConfig.demo_start: expected a list of 1 numbers"),
        (dict(demo_goal=[]), r"DmpConfig.demo_goal: expected a non-empty list"),
        (dict(goal_range=-2.0), r"DmpConfig.goal_range: expected a finite number > 0"),
    ],
)
def test_bad_dmp_config_raises_its_message(overrides, message):
    kwargs = dict(goal=[1.0], weights=[[0.0, 1.0]], demo_start=[0.0], demo_goal=[1.0])
    kwargs.update(overrides)
    with pytest.raises(ValueError, match=message):
        DmpPrimitive(DmpConfig(**kwargs))


@pytest.mark.parametrize(
    "times, positions, kwargs, message",
    [
        ([0.0, 1.0], [0.0, 1.0], {}, r"times: expected at least 3 increasing"),
        ([0.0, 2.0, 1.0], [0.0, 1.0, 2.0], {}, r"times: expected at least 3 increasing"),
        ([0.0, 1.0, 2.0], [0.0, 1.0], {}, r"positions: expected 3 finite samples"),
        ([0.0, 1.0, 2.0], [0.0, np.nan, 1.0], {}, r"positions: expected 3 finite samples"),
        ([0.0, 1.0, 2.0], [0.0, 0.5, 1.0], dict(num_basis=1), r"num_basis: expected an int"),
    ],
)
def test_bad_demonstration_raises_its_message(times, positions, kwargs, message):
    with pytest.raises(ValueError, match=message):
        fit_dmp(times, positions, **kwargs)
