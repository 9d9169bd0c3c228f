"""The movement primitives' kernels: compiled for float, run as written for AutoDiffXd and
Expression, and their exponential-Euler steps.

Every primitive kind and responsibility model is built as a float system and converted to
AutoDiffXd and Expression; at random states and inputs (saturated and unsaturated speeds,
orientation errors near a half turn and the quaternion sign flip, activations outside [0, 1],
several parents, a = 0 and a = 1) the converted systems' outputs and derivatives, evaluated,
are the float system's. The discrete systems' updates are checked against the step written
out, and the initialisation event against the initial state.
"""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.symbolic import Expression
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LinearSystem

from drake_hds.interface import ActivationInput, activation_or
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
    LinearAttractorLaw,
    LinearAttractorPrimitive,
    MovementPrimitive,
    OrientationAttractorConfig,
    OrientationAttractorLaw,
    OrientationAttractorPrimitive,
    PredictionConfig,
    SigmoidResponsibility,
    fit_dmp,
)
from drake_hds.primitives import kernels as pk
from drake_hds.primitives.laws import DmpLaw, FingersCloseLaw, rotation_vector_between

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


def _law(mp):
    return mp.parts[0]


def sample_points(mp, rng, k=40):
    """k random (x, inputs) with inputs a dict of the named input parts."""
    n, m = mp.num_y, mp.num_ydot
    law = _law(mp)
    num_parents = len(mp.parents)
    goal = np.asarray(mp.GetGoal(mp.CreateDefaultContext()))
    # Distances from the goal from 1e-3 to 1 (an attractor saturates above v_max / K).
    scales = np.geomspace(1e-3, 1.0, k)
    if isinstance(law, OrientationAttractorLaw):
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
        if isinstance(law, OrientationAttractorLaw):
            # y_hat: near y, far from it, or the other sign (the same orientation).
            y_hat = [y + 0.01 * rng.standard_normal(4), random_quaternion(rng), -y][i % 3]
        else:
            y_hat = y + 0.05 * rng.standard_normal(n)
        ds = ds_state_sample(mp, y, goal, scales[i % k], rng)
        a = rng.uniform(-0.5, 1.5, num_parents)
        if i < len(activation_values) * num_parents:
            a[i % num_parents] = activation_values[i % len(activation_values)]
        inputs = {"activation": a, "task_state": np.r_[y, ydot]}
        if mp.get_situation_input_port() is not None:
            size = mp.get_situation_input_port().size()
            inputs["situation"] = np.r_[0.5, 0.2, 0.6][:size] + 0.3 * rng.standard_normal(size)
        if mp.get_grasp_input_port() is not None:
            inputs["grasp"] = rng.uniform(0.0, 14.0, 2)
        points.append((np.r_[y_hat, ds], inputs))
    return points


def ds_state_sample(mp, y, goal, scale, rng):
    """The DS state; a latch puts the target at a distance of about ``scale`` from y."""
    law = _law(mp)
    num_ds = law.num_ds
    if isinstance(law, OrientationAttractorLaw):
        if not num_ds:
            return np.zeros(0)
        # target = goal q_L: q_L = conj(goal) twist y, not unit, either sign.
        twist = axis_angle_quaternion(rng.standard_normal(3), 3.0 * scale)
        conj_goal = goal * np.array([1.0, -1.0, -1.0, -1.0])
        q_L = quaternion_product(conj_goal, quaternion_product(twist, y))
        return q_L * rng.uniform(0.7, 1.3) * (1.0 if rng.random() < 0.5 else -1.0)
    if isinstance(law, DmpLaw):
        n = mp.num_y
        return np.r_[rng.uniform(0.0, 1.0), rng.standard_normal(n), rng.standard_normal(n)]
    if isinstance(law, FingersCloseLaw):  # F_hat (and L_hat)
        return rng.uniform(0.0, 12.0, num_ds)
    if num_ds:  # latched: target = goal + y_L
        return y - goal + scale * rng.standard_normal(num_ds) / math.sqrt(num_ds)
    return np.zeros(0)




# --------------------------------------------------------------------------------------------
# Evaluation.


def expected_activation(values):
    """The probabilistic OR, computed independently of activation_or."""
    clipped = np.clip(np.asarray(values, float), 0.0, 1.0)
    return clipped[0] if clipped.size == 1 else 1.0 - np.prod(1.0 - clipped)


PORTS = ("command", "signals", "task_command", "command_weight", "goal_distance",
         "responsibility", "prediction_error", "y_hat", "state")


def with_parents(mp, num_parents):
    """The same primitive with ``num_parents`` parents, each a vector of 3 with the MP's
    activation at index 1."""
    parents = [ActivationInput(f"parent{k}.child_activation", 3, 1) for k in range(num_parents)]
    return MovementPrimitive(mp.parts, name=mp.get_name(), parents=parents)


def evaluate(mp, x, inputs, convert):
    """Every output and the derivatives of ``mp`` (any scalar type) at state x and inputs,
    each value converted by ``convert`` to that scalar type; returned as floats."""
    context = mp.CreateDefaultContext()
    context.SetContinuousState(np.array([convert(v) for v in x]))
    for k, value in enumerate(inputs["activation"]):
        vector = np.array([convert(0.3), convert(value), convert(0.9)])
        if len(mp.parents) == 1 and mp.parents[0].size == 1:
            vector = np.array([convert(value)])
        mp.get_activation_input_port(k).FixValue(context, vector)
    for name in ("task_state", "situation", "grasp"):
        if name in inputs:
            mp.GetInputPort(name).FixValue(context, np.array([convert(v) for v in inputs[name]]))

    def value(v):
        if isinstance(v, AutoDiffXd):
            return v.value()
        if isinstance(v, Expression):
            return v.Evaluate()
        return float(v)

    with np.errstate(all="ignore"):
        result = {name: np.array([value(v) for v in mp.GetOutputPort(name).Eval(context)])
                  for name in PORTS}
        result["derivatives"] = np.array(
            [value(v) for v in mp.EvalTimeDerivatives(context).CopyToVector()])
    return result


@pytest.fixture(params=list(CASES), scope="module")
def case(request):
    return request.param, CASES[request.param]()


@pytest.mark.parametrize("num_parents", [1, 3])
def test_autodiff_and_expression_instantiations_give_the_float_system(case, num_parents):
    name, mp = case
    if num_parents > 1:
        mp = with_parents(mp, num_parents)
    rng = np.random.default_rng(len(name) + num_parents)
    converted = [(mp.ToAutoDiffXd(), AutoDiffXd), (mp.ToSymbolic(), Expression)]
    for x, inputs in sample_points(mp, rng, k=12):
        expected = evaluate(mp, x, inputs, float)
        a = expected_activation(inputs["activation"])
        assert expected["command_weight"][0] == pytest.approx(a, abs=1e-15)
        for system, scalar in converted:
            got = evaluate(system, x, inputs, scalar)
            for key, values in expected.items():
                np.testing.assert_allclose(got[key], values, rtol=RTOL, atol=ATOL,
                                           err_msg=f"{name}: {scalar.__name__} {key}")


def test_initial_state_is_what_the_initialization_event_sets(case):
    name, mp = case
    rng = np.random.default_rng(5)
    x, inputs = sample_points(mp, rng, k=3)[1]
    discrete = MovementPrimitive(mp.parts, name=mp.get_name(), time_step=0.01)
    for system in (mp, discrete):
        context = system.CreateDefaultContext()
        system.get_activation_input_port().FixValue(context, [0.5])
        for key in ("task_state", "situation", "grasp"):
            if key in inputs:
                system.GetInputPort(key).FixValue(context, inputs[key])
        expected = system.InitialState(inputs["task_state"], inputs.get("grasp"))
        n = system.num_y
        np.testing.assert_array_equal(expected[:n], inputs["task_state"][:n])
        simulator = Simulator(system, context)
        simulator.Initialize()
        np.testing.assert_allclose(system.GetStateVector(context), expected, rtol=0, atol=0,
                                   err_msg=name)


def test_a_discrete_step_of_an_attractor_is_the_exponential_euler_step():
    """y_hat and y_L each follow a signal that moves at ydot: z + phi f + (h - phi) ydot, with
    phi = (1 - exp(-lambda h)) / lambda, lambda = 1 / T_p and (1 - a) / T_L."""
    config = LinearAttractorConfig(name="lift", goal=[0.0, 0.0, 0.18], goal_reference="latched",
                                   gain=4.0, max_speed=0.12, latch_time_constant=0.02,
                                   prediction=PredictionConfig(time_constant=0.05))
    h = 0.02
    continuous = LinearAttractorPrimitive(config)
    discrete = LinearAttractorPrimitive(config, time_step=h)
    rng = np.random.default_rng(8)
    for a in (0.0, 0.4, 1.0):
        y, ydot = rng.normal(size=3), rng.normal(size=3)
        x = np.r_[y + 0.01 * rng.normal(size=3), y + 0.05 * rng.normal(size=3)]
        rates = []
        for system in (continuous, discrete):
            context = system.CreateDefaultContext()
            system.get_activation_input_port().FixValue(context, [a])
            system.get_task_state_input_port().FixValue(context, np.r_[y, ydot])
            system.SetStateVector(context, x)
            if system is continuous:
                rates = system.EvalTimeDerivatives(context).CopyToVector()
            else:
                updated = system.EvalUniquePeriodicDiscreteUpdate(context).value()

        def phi(rate):
            return h if rate == 0 else (1.0 - math.exp(-rate * h)) / rate

        expected = np.r_[
            x[:3] + phi(1 / 0.05) * rates[:3] + (h - phi(1 / 0.05)) * ydot,
            x[3:] + phi((1 - a) / 0.02) * rates[3:] + (h - phi((1 - a) / 0.02)) * ydot,
        ]
        np.testing.assert_allclose(updated, expected, rtol=1e-12, atol=1e-15)


def test_discrete_steps_of_a_reach_follow_its_continuous_solution():
    """A reach of a linear attractor on a point that follows 0.8 times its command with a
    lag of 50 ms: at 1 ms and at 20 ms the discrete primitive stays with the continuous one
    (RK3)."""
    config = LinearAttractorConfig(name="reach", goal=[0.3, -0.2, 0.1], gain=3.0,
                                   max_speed=0.5, prediction=PredictionConfig(
                                       time_constant=0.05, error_scale=0.02))

    def run(time_step):
        builder = DiagramBuilder()
        mp = builder.AddSystem(LinearAttractorPrimitive(config, time_step=time_step))
        # State [y; v]: ydot = v, vdot = 20 (0.8 ydot_des - v); the output is the state.
        I, Z = np.eye(3), np.zeros((3, 3))
        point = builder.AddSystem(LinearSystem(
            A=np.block([[Z, I], [Z, -20.0 * I]]), B=np.vstack([Z, 16.0 * I]),
            C=np.eye(6), D=np.zeros((6, 3))))
        builder.Connect(mp.get_task_command_output_port(), point.get_input_port())
        builder.Connect(point.get_output_port(), mp.get_task_state_input_port())
        one = builder.AddSystem(ConstantVectorSource([1.0]))
        builder.Connect(one.get_output_port(), mp.get_activation_input_port())
        diagram = builder.Build()
        simulator = Simulator(diagram)
        simulator.get_mutable_integrator().set_target_accuracy(1e-9)
        simulator.AdvanceTo(0.6)
        return mp.GetStateVector(mp.GetMyContextFromRoot(simulator.get_context()))

    reference = run(0.0)
    np.testing.assert_allclose(run(0.001), reference, atol=2e-4)
    np.testing.assert_allclose(run(0.02), reference, atol=5e-3)


def test_parts_combine_their_signals_and_stack_their_commands():
    """A primitive of a position and an orientation part: g = max, r = min, p = max over the
    parts, and its command is theirs one after the other, with the activation last."""
    position = LinearAttractorLaw(LinearAttractorConfig(
        name="p", goal=[0.1, 0.0, 0.0], gain=2.0, max_speed=1.0, goal_range=0.5,
        responsibility=ConstantResponsibility(0.7)))
    orientation_law = OrientationAttractorLaw(OrientationAttractorConfig(
        name="o", goal=GOAL_Q, gain=1.5, goal_range=0.4,
        responsibility=ConstantResponsibility(0.9)))
    both = MovementPrimitive([position, orientation_law], name="both")
    rng = np.random.default_rng(3)
    singles = [MovementPrimitive([law], name="one") for law in (position, orientation_law)]
    y = [rng.normal(size=3), random_quaternion(rng)]
    ydot = [rng.normal(size=3), rng.normal(size=3)]
    x = [y[0] + 0.01, y[1] + 0.02]
    outputs = []
    for system, k in zip(singles, (0, 1), strict=True):
        context = system.CreateDefaultContext()
        system.get_activation_input_port().FixValue(context, [0.6])
        system.get_task_state_input_port().FixValue(context, np.r_[y[k], ydot[k]])
        system.SetStateVector(context, x[k])
        outputs.append((system.get_signals_output_port().Eval(context).copy(),
                        system.get_command_output_port().Eval(context).copy()))
    context = both.CreateDefaultContext()
    both.get_activation_input_port().FixValue(context, [0.6])
    both.get_task_state_input_port().FixValue(context, np.r_[y[0], ydot[0], y[1], ydot[1]])
    both.SetStateVector(context, np.r_[x[0], x[1]])
    (s0, c0), (s1, c1) = outputs
    np.testing.assert_array_equal(both.get_signals_output_port().Eval(context),
                                  [max(s0[0], s1[0]), min(s0[1], s1[1]), max(s0[2], s1[2])])
    np.testing.assert_array_equal(both.get_command_output_port().Eval(context),
                                  np.r_[c0[:3], c1[:3], 0.6])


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
    scratch = np.zeros(4)
    for angle in (0.0, 1e-300, 1e-14, 1e-9, 1e-3, 1.0, math.pi - 1e-9):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        q_from = random_quaternion(rng)
        q_to = quaternion_product(axis_angle_quaternion(axis, angle), q_from)
        for sign in (1.0, -1.0):
            e = rotation_vector_between(q_from, sign * q_to)
            np.testing.assert_allclose(e, angle * axis, rtol=1e-12, atol=1e-15)
            assert pk.rotation_angle(q_from, sign * q_to, scratch) == pytest.approx(
                angle, rel=1e-12, abs=1e-15)
    # Any norms.
    q_from, q_to = random_quaternion(rng), random_quaternion(rng)
    np.testing.assert_allclose(
        rotation_vector_between(3.0 * q_from, 0.2 * q_to),
        rotation_vector_between(q_from, q_to),
        rtol=1e-14,
    )
