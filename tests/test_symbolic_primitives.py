"""The movement primitives as SymbolicVectorSystems agree with the Python LeafSystems.

Every primitive kind and responsibility model is built both ways (the LeafSystem and
``MakeSymbolicSystem``), and the symbolic system's derivatives and outputs are compared with
the LeafSystem's at random states and inputs: saturated and unsaturated speeds, orientation
errors near a half turn and the quaternion sign flip, activations outside [0, 1], several
parents, a = 0 and a = 1. InitialState is compared with the initialisation event, and short
explicit-Euler simulations of both systems end in the same state.
"""

import math
import zlib

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

from drake_hds.primitives import (
    AvoidBox,
    ConstantResponsibility,
    DmpConfig,
    DmpPrimitive,
    FingersClosePrimitive,
    FingersConfig,
    FingersOpenPrimitive,
    GaussianMixtureResponsibility,
    LinearAttractorConfig,
    LinearAttractorPrimitive,
    MovementPrimitive,
    OrientationAttractorConfig,
    OrientationAttractorPrimitive,
    PredictionConfig,
    SigmoidResponsibility,
    SymbolicPrimitive,
    activation_or,
    fit_dmp,
)
from drake_hds.primitives.attractor import rotation_angle, rotation_vector_between

RTOL = 1e-12
ATOL = 1e-12

GOAL_Q = RotationMatrix(RollPitchYaw(0.3, -0.5, 0.9)).ToQuaternion().wxyz().tolist()

GMM_3 = dict(
    centers=[[0.6, 0.0, 0.3], [0.4, 0.4, 0.2]],
    widths=[[0.2, 0.3, 0.15], [0.1, 0.1, 0.1]],
    weights=[0.9, 0.6],
)


def linear(**overrides):
    kwargs = dict(
        name="reach",
        goal=[0.3, -0.2, 0.1],
        gain=3.0,
        max_speed=0.5,
        goal_range=0.8,
        prediction=PredictionConfig(time_constant=0.02, error_scale=0.05),
    )
    kwargs.update(overrides)
    return LinearAttractorPrimitive(LinearAttractorConfig(**kwargs))


def orientation(**overrides):
    kwargs = dict(name="orient", goal=GOAL_Q, gain=2.0, max_speed=0.8, goal_range=0.5)
    kwargs.update(overrides)
    return OrientationAttractorPrimitive(OrientationAttractorConfig(**kwargs))


def fingers(**overrides):
    kwargs = dict(name="fingers", goal=[1.2, 1.2, 1.2], gain=4.0, max_speed=1.5, grasp_force=8.0)
    kwargs.update(overrides)
    return FingersConfig(**kwargs)


def dmp_fitted():
    t = np.linspace(0.0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    demo = np.stack([0.2 + 0.5 * s, 0.3 - 0.2 * s + 0.05 * np.sin(2 * np.pi * t) ** 2], axis=1)
    return DmpPrimitive(
        fit_dmp(
            t,
            demo,
            num_basis=12,
            name="dmp",
            responsibility=SigmoidResponsibility(
                source="task_state", direction=[1.0, -1.0], threshold=0.1, steepness=8.0
            ),
        )
    )


def dmp_unscaled_dimension():
    return DmpPrimitive(
        DmpConfig(
            name="dmp_unscaled",
            goal=[1.0, -0.5],
            duration=2.0,
            weights=[[3.0, -1.0, 2.0], [0.5, 0.0, -4.0]],
            demo_start=[0.0, 0.0],
            demo_goal=[0.5, 0.0],  # second dimension: zero amplitude, not scaled
            responsibility=GaussianMixtureResponsibility(
                centers=[[0.0, 0.0]], widths=[[0.5, 0.4]], weights=[0.8]
            ),
        )
    )


CASES = {
    "linear": lambda: linear(),
    "linear_latched": lambda: linear(goal=[0.0, 0.0, 0.18], goal_reference="latched"),
    # The box 5 cm above the goal: samples inside it, on its faces and edges, and beyond.
    "linear_avoid": lambda: linear(avoid=AvoidBox(
        center=[0.3, -0.2, 0.25], half_extents=[0.1, 0.1, 0.1], influence=0.05)),
    "linear_gmm_situation": lambda: linear(
        responsibility=GaussianMixtureResponsibility(**GMM_3)
    ),
    "linear_sigmoid_situation": lambda: linear(
        responsibility=SigmoidResponsibility(direction=[0.0, 0.0, 1.0], threshold=0.7)
    ),
    "linear_gmm_task_state": lambda: linear(
        responsibility=GaussianMixtureResponsibility(source="task_state", **GMM_3)
    ),
    "linear_sigmoid_task_state": lambda: linear(
        responsibility=SigmoidResponsibility(
            source="task_state", direction=[0.0, 1.0, 0.5], threshold=0.05, steepness=-40.0
        )
    ),
    "linear_constant_partial": lambda: linear(responsibility=ConstantResponsibility(0.85)),
    "orientation": lambda: orientation(
        responsibility=SigmoidResponsibility(direction=[0.0, 0.0, 1.0], threshold=0.7)
    ),
    "orientation_identity_goal": lambda: orientation(goal=[1.0, 0.0, 0.0, 0.0]),
    "orientation_latched": lambda: orientation(
        goal_reference="latched",
        responsibility=GaussianMixtureResponsibility(
            source="task_state", centers=[[1.0, 0.0, 0.0, 0.0]], widths=[[0.5] * 4]
        ),
    ),
    "orientation_latched_identity": lambda: orientation(
        goal=[1.0, 0.0, 0.0, 0.0], goal_reference="latched", max_speed=0.5
    ),
    "fingers_open": lambda: FingersOpenPrimitive(fingers(goal=[0.0, 0.0, 0.0])),
    "fingers_close": lambda: FingersClosePrimitive(fingers()),
    "fingers_close_load": lambda: FingersClosePrimitive(fingers(load_error_scale=2.0)),
    "dmp": dmp_fitted,
    "dmp_unscaled_dimension": dmp_unscaled_dimension,
}


# --------------------------------------------------------------------------------------------
# Random states and inputs.


def random_quaternion(rng):
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def axis_angle_quaternion(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[math.cos(angle / 2), math.sin(angle / 2) * axis]


def quaternion_product(q, p):
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = p
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + w2 * x1 + y1 * z2 - z1 * y2,
            w1 * y2 + w2 * y1 + z1 * x2 - x1 * z2,
            w1 * z2 + w2 * z1 + x1 * y2 - y1 * x2,
        ]
    )


def orientation_samples(rng, goal, k):
    """y (unit quaternions) around the goal: random, tiny and near-half-turn errors, both
    signs of the quaternion."""
    goal = np.asarray(goal, float)
    angles = [1e-14, 1e-9, 1e-4, 0.05, 0.3, 1.0, 2.5, math.pi - 1e-6, math.pi + 1e-6]
    out = [goal.copy(), -goal]
    for angle in angles:
        out.append(quaternion_product(axis_angle_quaternion(rng.standard_normal(3), angle), goal))
    while len(out) < k:
        out.append(random_quaternion(rng))
    return [q if rng.random() < 0.6 else -q for q in out]


def sample_points(mp, sp: SymbolicPrimitive, rng, k=40):
    """k random (x, inputs) with inputs a dict of the named input parts."""
    n, m = mp.num_y, mp.num_ydot
    goal = np.asarray(mp.GetGoal(mp.CreateDefaultContext()))
    # Distances from the goal from 1e-3 to 1 (an attractor saturates above v_max / K).
    scales = np.geomspace(1e-3, 1.0, k)
    if isinstance(mp, OrientationAttractorPrimitive):
        ys = orientation_samples(rng, goal, k)
        if goal[0] == 1.0:  # identity goal: an error of exactly a half turn (d_w = 0)
            ys[-1] = np.array([0.0, 1.0, 0.0, 0.0])
    else:
        ys = [goal + s * rng.standard_normal(n) / math.sqrt(n) for s in scales]
    activation_values = [0.0, 1.0, -0.3, 1.4, 0.5]
    points = []
    for i, y in enumerate(ys):
        y = np.asarray(y, float)
        ydot = rng.standard_normal(m)
        if isinstance(mp, OrientationAttractorPrimitive):
            # y_hat: near y, far from it, or the other sign (the same orientation).
            y_hat = [y + 0.01 * rng.standard_normal(4), random_quaternion(rng), -y][i % 3]
        else:
            y_hat = y + 0.05 * rng.standard_normal(n)
        ds = ds_state_sample(mp, y, goal, scales[i % k], rng)
        a = rng.uniform(-0.5, 1.5, sp.num_parents)
        if i < len(activation_values) * sp.num_parents:
            a[i % sp.num_parents] = activation_values[i % len(activation_values)]
        inputs = {"activation": a, "task_state": np.r_[y, ydot]}
        if sp.situation is not None:
            size = sp.situation.stop - sp.situation.start
            inputs["situation"] = np.r_[0.5, 0.2, 0.6][:size] + 0.3 * rng.standard_normal(size)
        for sensed in ("grasp_force", "held_load"):
            if sp.has_input(sensed):
                inputs[sensed] = rng.uniform(0.0, 14.0, 1)
        points.append((np.r_[y_hat, ds], inputs))
    return points


def ds_state_sample(mp, y, goal, scale, rng):
    """The DS state; a latch puts the target at a distance of about ``scale`` from y."""
    num_ds = len(mp._ds_default)
    if isinstance(mp, OrientationAttractorPrimitive):
        if not num_ds:
            return np.zeros(0)
        # target = goal q_L: q_L = conj(goal) twist y, not unit, either sign.
        twist = axis_angle_quaternion(rng.standard_normal(3), 3.0 * scale)
        conj_goal = goal * np.array([1.0, -1.0, -1.0, -1.0])
        q_L = quaternion_product(conj_goal, quaternion_product(twist, y))
        return q_L * rng.uniform(0.7, 1.3) * (1.0 if rng.random() < 0.5 else -1.0)
    if isinstance(mp, DmpPrimitive):
        n = mp.num_y
        return np.r_[rng.uniform(0.0, 1.0), rng.standard_normal(n), rng.standard_normal(n)]
    if isinstance(mp, FingersClosePrimitive):  # F_hat (and L_hat)
        return rng.uniform(0.0, 12.0, num_ds)
    if num_ds:  # latched: target = goal + y_L
        return y - goal + scale * rng.standard_normal(num_ds) / math.sqrt(num_ds)
    return np.zeros(0)


# --------------------------------------------------------------------------------------------
# Evaluation of both systems.


def expected_activation(values):
    """The probabilistic OR, computed independently of activation_or."""
    clipped = np.clip(np.asarray(values, float), 0.0, 1.0)
    return clipped[0] if clipped.size == 1 else 1.0 - np.prod(1.0 - clipped)


def set_python_inputs(mp, context, inputs):
    a = inputs["activation"]
    # One parent: the raw value (the MP clips it); several: their OR.
    mp.get_activation_input_port().FixValue(
        context, [a[0] if len(a) == 1 else expected_activation(a)]
    )
    mp.get_task_state_input_port().FixValue(context, inputs["task_state"])
    if "situation" in inputs:
        mp.get_situation_input_port().FixValue(context, inputs["situation"])
    for sensed in mp.extra_input_names():
        mp.get_extra_input_port(sensed).FixValue(context, inputs[sensed])


def symbolic_input(sp, inputs):
    u = np.full(sp.num_inputs, np.nan)
    for part, values in inputs.items():
        u[sp.input_slice(part)] = values
    assert np.all(np.isfinite(u))
    return u


PORTS = (
    "task_command",
    "command_weight",
    "goal_distance",
    "responsibility",
    "prediction_error",
    "state",
)


def python_outputs(mp, context):
    return {name: getattr(mp, f"get_{name}_output_port")().Eval(context) for name in PORTS}


@pytest.fixture(params=list(CASES), scope="module")
def case(request):
    mp = CASES[request.param]()
    return request.param, mp


@pytest.mark.parametrize("num_parents", [1, 3])
def test_symbolic_system_agrees_with_the_python_system(case, num_parents):
    name, mp = case
    sp = mp.MakeSymbolicSystem(num_parents)
    system = sp.system
    py_context = mp.CreateDefaultContext()
    sym_context = system.CreateDefaultContext()
    rng = np.random.default_rng(zlib.crc32(name.encode()) + num_parents)
    saturated = []
    for x, inputs in sample_points(mp, sp, rng):
        py_context.SetContinuousState(x)
        set_python_inputs(mp, py_context, inputs)
        sym_context.SetContinuousState(x)
        system.get_input_port().FixValue(sym_context, symbolic_input(sp, inputs))
        where = f"{name}: x = {x!r}, inputs = {inputs!r}"
        np.testing.assert_allclose(
            system.EvalTimeDerivatives(sym_context).CopyToVector(),
            mp.EvalTimeDerivatives(py_context).CopyToVector(),
            rtol=RTOL,
            atol=ATOL,
            err_msg=where,
        )
        y = system.get_output_port().Eval(sym_context)
        expected = python_outputs(mp, py_context)
        for part in PORTS:
            np.testing.assert_allclose(
                y[sp.output_slice(part)],
                expected[part],
                rtol=RTOL,
                atol=ATOL,
                err_msg=f"{part}: {where}",
            )
        assert y[sp.command_weight][0] == pytest.approx(
            expected_activation(inputs["activation"]), abs=1e-15
        )
        if not isinstance(mp, DmpPrimitive):
            speed = np.linalg.norm(expected["task_command"])
            max_speed = mp._v_max if hasattr(mp, "_v_max") else mp._w_max
            saturated.append(speed > max_speed - 1e-9)
    if saturated:
        assert any(saturated) and not all(saturated), "expected both speed regimes"


def test_layout_and_system_properties(case):
    name, mp = case
    sp = mp.MakeSymbolicSystem(2)
    system = sp.system
    n, m = mp.num_y, mp.num_ydot
    assert system.get_name() == mp.get_name()
    assert (sp.num_y, sp.num_ydot, sp.num_parents) == (n, m, 2)
    assert sp.num_states == mp.CreateDefaultContext().num_continuous_states()
    assert system.CreateDefaultContext().num_continuous_states() == sp.num_states
    assert system.num_numeric_parameter_groups() == 0
    assert system.num_input_ports() == 1 and system.num_output_ports() == 1
    assert system.get_input_port().size() == sp.num_inputs == sum(sp.input_sizes())
    assert system.get_output_port().size() == sp.num_outputs == sum(sp.output_sizes())
    assert sp.activation == slice(0, 2)
    assert sp.task_state == slice(2, 2 + n + m)
    expected_inputs = ["activation", "task_state"]
    if mp.get_situation_input_port() is not None:
        expected_inputs.append("situation")
        assert sp.situation.stop - sp.situation.start == mp.get_situation_input_port().size()
    else:
        assert sp.situation is None
    expected_inputs += mp.extra_input_names()
    assert [part for part, _ in sp.inputs] == expected_inputs
    assert [part for part, _ in sp.outputs] == list(PORTS)
    assert sp.output_sizes() == [m, 1, 1, 1, 1, sp.num_states]
    assert sp.task_command == slice(0, m)
    assert (sp.command_weight, sp.goal_distance) == (slice(m, m + 1), slice(m + 1, m + 2))
    assert (sp.responsibility, sp.prediction_error) == (
        slice(m + 2, m + 3),
        slice(m + 3, m + 4),
    )
    assert sp.state == slice(m + 4, m + 4 + sp.num_states)
    assert sp.y_hat == slice(m + 4, m + 4 + n)


def test_initial_state_is_what_the_initialization_event_sets(case):
    name, mp = case
    rng = np.random.default_rng(5)
    sp = mp.MakeSymbolicSystem()
    for x, inputs in sample_points(mp, sp, rng, k=5):
        context = mp.CreateDefaultContext()
        context.SetContinuousState(np.full_like(x, 7.0))
        set_python_inputs(mp, context, inputs)
        simulator = Simulator(mp, context)
        simulator.Initialize()
        y = inputs["task_state"][: mp.num_y]
        extra = {k: v for k, v in inputs.items() if k in mp.extra_input_names()}
        initial = mp.InitialState(y, extra)
        np.testing.assert_array_equal(context.get_continuous_state_vector().CopyToVector(), initial)
        np.testing.assert_array_equal(initial[: mp.num_y], y)
        if isinstance(mp, FingersClosePrimitive):
            sensed = [inputs[k][0] for k in mp.extra_input_names()]
            np.testing.assert_array_equal(initial[mp.num_y :], sensed)
        # InitializeFromTaskState sets the same.
        other = mp.CreateDefaultContext()
        set_python_inputs(mp, other, inputs)
        mp.InitializeFromTaskState(other, y)
        np.testing.assert_array_equal(other.get_continuous_state_vector().CopyToVector(), initial)


def test_euler_simulations_of_both_systems_end_in_the_same_state(case):
    name, mp = case
    sp = mp.MakeSymbolicSystem(2)
    rng = np.random.default_rng(11)
    _, inputs = sample_points(mp, sp, rng, k=12)[7]
    inputs["activation"] = np.array([0.35, 0.2])  # partly on: the latch and the DMP move
    py_context = mp.CreateDefaultContext()
    set_python_inputs(mp, py_context, inputs)
    sym_context = sp.system.CreateDefaultContext()
    sp.system.get_input_port().FixValue(sym_context, symbolic_input(sp, inputs))
    y = inputs["task_state"][: mp.num_y]
    extra = {k: v for k, v in inputs.items() if k in mp.extra_input_names()}
    sym_context.SetContinuousState(mp.InitialState(y, extra))
    final = []
    for system, context in ((mp, py_context), (sp.system, sym_context)):
        simulator = Simulator(system, context)
        ResetIntegratorFromFlags(simulator, scheme="explicit_euler", max_step_size=1e-3)
        simulator.Initialize()
        simulator.AdvanceTo(0.5)
        final.append(context.get_continuous_state_vector().CopyToVector())
    assert not np.allclose(final[0], mp.InitialState(y, extra), atol=1e-6)
    np.testing.assert_allclose(final[1], final[0], rtol=1e-10, atol=1e-10)


def test_goal_override_matches_set_goal():
    mp = linear()
    goal = [0.1, 0.4, -0.2]
    sp = mp.MakeSymbolicSystem(goal=goal)
    context = mp.CreateDefaultContext()
    mp.SetGoal(context, goal)
    task = np.r_[0.0, 0.1, 0.2, 0.3, 0.0, -0.1]
    mp.get_activation_input_port().FixValue(context, [0.6])
    mp.get_task_state_input_port().FixValue(context, task)
    sym_context = sp.system.CreateDefaultContext()
    sp.system.get_input_port().FixValue(sym_context, np.r_[0.6, task])
    x = np.r_[0.05, 0.1, 0.2]
    context.SetContinuousState(x)
    sym_context.SetContinuousState(x)
    np.testing.assert_allclose(
        sp.system.get_output_port().Eval(sym_context)[sp.task_command],
        mp.get_task_command_output_port().Eval(context),
        rtol=RTOL,
    )


def test_symbolic_system_errors():
    mp = linear()
    with pytest.raises(ValueError, match="num_parents: expected an integer >= 1"):
        mp.MakeSymbolicSystem(0)
    with pytest.raises(ValueError, match="goal: expected 3 finite numbers"):
        mp.MakeSymbolicSystem(goal=[0.0, 1.0])
    close = FingersClosePrimitive(fingers())
    with pytest.raises(ValueError, match="needs the measured grasp_force"):
        close.InitialState([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="InitialState: y: expected 3 numbers"):
        mp.InitialState([0.0, 0.0])

    class Bare(MovementPrimitive):  # no equations
        pass

    bare = Bare(
        name="bare",
        goal=[0.0],
        prediction=PredictionConfig(),
        responsibility=ConstantResponsibility(),
    )
    with pytest.raises(NotImplementedError, match="Bare does not implement _command"):
        bare.MakeSymbolicSystem()


def test_activation_or():
    for a in (-0.5, 0.0, 0.3, 0.7, 1.0, 1.5, float("nan")):
        assert activation_or([a]) == (0.0 if math.isnan(a) else min(1.0, max(0.0, a)))
    assert activation_or([0.0, 0.0, 0.0]) == 0.0
    assert activation_or([0.2, 1.0, 0.0]) == 1.0
    assert activation_or(np.array([0.5, 0.5])) == pytest.approx(0.75, abs=1e-16)
    assert activation_or([-1.0, 0.4]) == pytest.approx(0.4, abs=1e-16)
    assert activation_or([2.0, 0.4]) == 1.0
    with pytest.raises(ValueError, match="at least one activation"):
        activation_or([])


def test_rotation_vector_small_angles_and_half_turns():
    rng = np.random.default_rng(2)
    for angle in (0.0, 1e-300, 1e-14, 1e-9, 1e-3, 1.0, math.pi - 1e-9):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        q_from = random_quaternion(rng)
        q_to = quaternion_product(axis_angle_quaternion(axis, angle), q_from)
        for sign in (1.0, -1.0):
            e = rotation_vector_between(q_from, sign * q_to)
            np.testing.assert_allclose(e, angle * axis, rtol=1e-12, atol=1e-15)
            assert rotation_angle(q_from, sign * q_to) == pytest.approx(angle, rel=1e-12, abs=1e-15)
    # Any norms.
    q_from, q_to = random_quaternion(rng), random_quaternion(rng)
    np.testing.assert_allclose(
        rotation_vector_between(3.0 * q_from, 0.2 * q_to),
        rotation_vector_between(q_from, q_to),
        rtol=1e-14,
    )
