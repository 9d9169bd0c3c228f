"""ActivationDynamics (paper Eq. 3-12) against the equations written out, in simulation, and
with Drake's scalar conversion and Linearize."""

import dataclasses
import math

import numpy as np
import pytest
from paper_table_i import TABLE_I_W_G, TABLE_I_W_I, W0
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Evaluate, Variable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Linearize, VectorLogSink

from drake_hds.errors import SimulationDivergedError
from drake_hds.neural import STIMULUS_TERM_NAMES, ActivationDynamics, ActivationDynamicsParams
from drake_hds.neural.analysis import (
    NeuronParams,
    bifurcation_stimuli,
    fix_inputs,
    network_fixed_points,
    neuron_fixed_points,
)

#: Table I, Frontal Grasp Box: Pre-Grasp, Grasp, Fingers Open, Fingers Close, Lift.
TABLE_I_NAMES = ["pre_grasp", "grasp", "open", "close", "lift"]


def table_i_params(**kwargs) -> ActivationDynamicsParams:
    return ActivationDynamicsParams(
        # Copies: a test below changes the caller's matrices after construction.
        children=list(TABLE_I_NAMES),
        W_i=[list(r) for r in TABLE_I_W_I],
        W_g=[list(r) for r in TABLE_I_W_G],
        tau=[0.1, 0.15, 0.1, 0.2, 0.15], **kwargs
    )


def _random_inputs(rng, n):
    return dict(
        a_AD=rng.uniform(0, 1), g=rng.uniform(0, 1, n), r=rng.uniform(0, 1, n),
        p=rng.uniform(0, 1, n), C=rng.uniform(0, 1),
    )


def _expected_derivatives(params, x, inp):
    """Eq. 3-12 and the continuous Eq. 11, written out neuron by neuron."""
    n = len(params.children)
    u, c = x[:n], x[n:]
    f = [1.0 / (1.0 + math.exp(-params.beta * ui)) for ui in u]
    tau = params.tau if len(params.tau) == n else params.tau * n
    du, dc = [], []
    for i in range(n):
        s = params.w_e * inp["a_AD"]
        s += sum(params.W_i[i][k] * f[k] for k in range(n) if k != i)
        s += sum(params.W_g[i][j] * inp["g"][j] for j in range(n))
        s -= params.w_r * (1 - inp["r"][i]) + params.w_p * inp["p"][i] + params.w_c * c[i]
        rate = -u[i] - params.kappa * u[i] ** 3 + params.h + params.w0 * f[i] + s
        du.append(rate / tau[i])
        target = f[i] * inp["C"]
        rise = max(target - c[i], 0.0) / params.cost_rise_time
        dc.append(rise - c[i] / params.cost_decay_time)
    return np.array(du + dc)


@pytest.mark.parametrize("seed", range(5))
def test_derivatives_match_equations_written_out(seed):
    rng = np.random.default_rng(seed)
    params = table_i_params(kappa=0.1, w_c=4.0)
    system = ActivationDynamics(params)
    context = system.CreateDefaultContext()
    inp = _random_inputs(rng, 5)
    fix_inputs(system, context, **inp)
    x = np.concatenate([rng.uniform(-3, 3, 5), rng.uniform(0, 1, 5)])
    context.SetContinuousState(x)
    np.testing.assert_allclose(
        system.EvalTimeDerivatives(context).CopyToVector(),
        _expected_derivatives(params, x, inp), rtol=1e-12, atol=1e-12,
    )
    # The stimulus terms add up to the stimulus, and each is the written-out term.
    terms = system.GetOutputPort("stimulus_terms").Eval(context).reshape(6, 5)
    np.testing.assert_allclose(terms.sum(axis=0), system.GetOutputPort("stimulus").Eval(context))
    by_name = dict(zip(STIMULUS_TERM_NAMES, terms, strict=True))
    np.testing.assert_allclose(by_name["base_excitation"], params.w_e * inp["a_AD"])
    np.testing.assert_allclose(by_name["responsibility"], -params.w_r * (1 - inp["r"]))
    np.testing.assert_allclose(by_name["predicted_cost"], -params.w_c * x[5:])


@pytest.mark.parametrize("seed", range(3))
def test_gated_children_get_the_activation_times_the_neuron_output(seed):
    """With gate_children the children get a_AD f(u_i); the neurons' dynamics and every
    other output are those of the ungated network."""
    rng = np.random.default_rng(seed)
    inp = _random_inputs(rng, 5)
    x = np.concatenate([rng.uniform(-3, 3, 5), rng.uniform(0, 1, 5)])
    evaluated = []
    for gate in (False, True):
        system = ActivationDynamics(table_i_params(kappa=0.1, w_c=4.0, gate_children=gate))
        context = system.CreateDefaultContext()
        fix_inputs(system, context, **inp)
        context.SetContinuousState(x)
        evaluated.append((system, context))
    (plain, plain_context), (gated, gated_context) = evaluated
    f = plain.GetOutputPort("child_activation").Eval(plain_context)
    np.testing.assert_allclose(f, 1.0 / (1.0 + np.exp(-5.0 * x[:5])), rtol=1e-10)
    np.testing.assert_allclose(
        gated.GetOutputPort("child_activation").Eval(gated_context), inp["a_AD"] * f,
        rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(gated.EvalTimeDerivatives(gated_context).CopyToVector(),
                                  plain.EvalTimeDerivatives(plain_context).CopyToVector())
    for i in range(plain.num_output_ports()):
        name = plain.get_output_port(i).get_name()
        if name != "child_activation":
            np.testing.assert_array_equal(gated.GetOutputPort(name).Eval(gated_context),
                                          plain.get_output_port(i).Eval(plain_context), name)
    # It reads the activation and the state, not the children: no loop with them.
    port = gated.GetOutputPort("child_activation").get_index()
    a_index = gated.get_activation_input_port().get_index()
    for i in range(gated.num_input_ports()):
        assert gated.HasDirectFeedthrough(i, port) == (i == a_index), i


def test_outputs_depend_on_state_only_where_declared():
    system = ActivationDynamics(table_i_params())
    for port in ("child_activation", "potential", "cost_inhibition"):
        for i in range(system.num_input_ports()):
            assert not system.HasDirectFeedthrough(
                i, system.GetOutputPort(port).get_index()
            ), port
    # g, r, p go up to the parent and must not depend on the parent's activation.
    a_index = system.get_activation_input_port().get_index()
    assert not system.HasDirectFeedthrough(a_index, system.GetOutputPort("signals").get_index())


def test_scalar_conversion_gives_the_same_dynamics():
    rng = np.random.default_rng(7)
    params = table_i_params(w_c=1.0)
    system = ActivationDynamics(params)
    context = system.CreateDefaultContext()
    fix_inputs(system, context, **_random_inputs(rng, 5))
    x = rng.uniform(-2, 2, 10)
    context.SetContinuousState(x)
    expected = system.EvalTimeDerivatives(context).CopyToVector()

    ad = system.ToAutoDiffXd()
    ad_context = ad.CreateDefaultContext()
    ad.FixInputPortsFrom(system, context, ad_context)
    ad_context.SetContinuousState([AutoDiffXd(v, np.eye(10)[k]) for k, v in enumerate(x)])
    ad_xdot = ad.EvalTimeDerivatives(ad_context).CopyToVector()
    np.testing.assert_allclose([v.value() for v in ad_xdot], expected, rtol=1e-12)
    # The autodiff Jacobian agrees with central differences.
    J = np.array([v.derivatives() for v in ad_xdot])
    J_fd = np.zeros((10, 10))
    for k in range(10):
        for sign in (1, -1):
            context.SetContinuousState(x + sign * 1e-6 * np.eye(10)[k])
            J_fd[:, k] += sign * system.EvalTimeDerivatives(context).CopyToVector() / 2e-6
    np.testing.assert_allclose(J, J_fd, atol=1e-5)

    symbolic = system.ToSymbolic()
    sym_context = symbolic.CreateDefaultContext()
    symbolic.FixInputPortsFrom(system, context, sym_context)
    xs = [Variable(f"x{k}") for k in range(10)]
    sym_context.SetContinuousState(xs)
    sym_xdot = symbolic.EvalTimeDerivatives(sym_context).CopyToVector()
    env = dict(zip(xs, x, strict=True))
    np.testing.assert_allclose(
        [Evaluate([e], env)[0, 0] for e in sym_xdot], expected, rtol=1e-10, atol=1e-12
    )
    assert symbolic.get_name() == system.get_name()


def _simulate_neuron(params, stimulus_segments, u0=None):
    """A one-neuron network (w_e = 1, a_AD = s) simulated through [(s, duration), ...];
    returns the potential at the end of each segment."""
    system = ActivationDynamics(params)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    if u0 is not None:
        context.SetContinuousState([u0, 0.0])
    ends = []
    t = 0.0
    for stimulus, duration in stimulus_segments:
        fix_inputs(system, context, **stimulus)
        t += duration
        simulator.AdvanceTo(t)
        ends.append(context.get_continuous_state_vector()[0])
    return ends


def test_simulation_through_the_bifurcation():
    neuron = NeuronParams()
    s_lower, s_upper = bifurcation_stimuli(neuron)
    # The stimulus is the child's goal distance (W_g = 1), which can take any value.
    params = ActivationDynamicsParams(
        children=["n"], W_i=[[W0]], W_g=[[1.0]], tau=[0.1], w_e=0.0, w_r=0.0, w_p=0.0
    )
    def at(s):
        return dict(a_AD=0.0, g=s, r=1.0, p=0.0)

    lower, upper = [p.u for p in neuron_fixed_points(neuron, s_upper - 0.02)][::2]
    # Just below the fold the resting neuron settles on the lower fixed point ...
    (u_below,) = _simulate_neuron(params, [(at(s_upper - 0.02), 5.0)])
    assert u_below == pytest.approx(lower, abs=1e-3)
    # ... just above it, it switches to the only (upper) fixed point.
    (u_above,) = _simulate_neuron(params, [(at(s_upper + 0.02), 5.0)])
    assert u_above == pytest.approx(neuron_fixed_points(neuron, s_upper + 0.02)[0].u, abs=1e-3)
    assert u_above > 2.0
    # And symmetrically an active neuron survives just above s_lower and falls just below it.
    (on,) = _simulate_neuron(params, [(at(s_lower + 0.02), 5.0)], u0=1.8)
    assert on > 0.5
    (off,) = _simulate_neuron(params, [(at(s_lower - 0.02), 5.0)], u0=1.8)
    assert off < -2.0
    assert upper > lower


def test_hysteresis_responsibility_switches_on_and_the_neuron_stays_on():
    # Paper Section III-A: a_AD = 1, w_e = 2, w_r = 2: on for r > ~0.5, sustained at r = 0.
    params = ActivationDynamicsParams(
        children=["n"], W_i=[[W0]], W_g=[[0.0]], tau=[0.1], w_e=2.0, w_r=2.0, w_p=0.0
    )
    def with_r(r):
        return dict(a_AD=1.0, g=0.0, r=r, p=0.0)

    # r = 0.45 is below the threshold: the neuron stays at rest.
    (u,) = _simulate_neuron(params, [(with_r(0.45), 3.0)])
    assert u < -0.5
    u_on, u_after = _simulate_neuron(params, [(with_r(0.6), 3.0), (with_r(0.0), 3.0)])
    assert u_on > 1.0
    # Responsibility back to 0: the active fixed point still exists (s = 0 > s_lower).
    assert u_after > 1.0
    assert u_after == pytest.approx(neuron_fixed_points(NeuronParams(), 0.0)[-1].u, abs=1e-3)


def test_cost_inhibition_rises_to_the_target_and_decays_with_its_time_constant():
    params = ActivationDynamicsParams(
        children=["n"], W_i=[[W0]], W_g=[[0.0]], tau=[0.1], w_c=0.0,
        cost_decay_time=0.5, cost_rise_time=0.01,
    )
    system = ActivationDynamics(params)
    simulator = Simulator(system)
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    context = simulator.get_mutable_context()
    u_active = neuron_fixed_points(NeuronParams(), 2.0)[-1].u
    context.SetContinuousState([u_active, 0.0])
    inputs = dict(a_AD=1.0, g=0.0, r=1.0, p=0.0)
    fix_inputs(system, context, **inputs, C=0.8)
    simulator.AdvanceTo(0.2)
    f_u = 1.0 / (1.0 + math.exp(-5.0 * context.get_continuous_state_vector()[0]))
    c_peak = context.get_continuous_state_vector()[1]
    # Balance of rise and decay: c = f C decay / (decay + rise).
    assert c_peak == pytest.approx(f_u * 0.8 * 0.5 / 0.51, rel=1e-4)
    fix_inputs(system, context, **inputs, C=0.0)
    simulator.AdvanceTo(1.2)
    c_end = context.get_continuous_state_vector()[1]
    assert c_end == pytest.approx(c_peak * math.exp(-1.0 / 0.5), rel=1e-4)


def test_unconnected_predicted_cost_means_zero():
    params = table_i_params(w_c=4.0)
    system = ActivationDynamics(params)
    context = system.CreateDefaultContext()
    inp = dict(a_AD=1.0, g=np.full(5, 0.5), r=np.ones(5), p=np.zeros(5))
    system.get_activation_input_port().FixValue(context, [1.0])
    for i in range(5):
        system.get_child_signals_input_port(i).FixValue(
            context, [inp["g"][i], inp["r"][i], inp["p"][i]])
    assert not system.get_predicted_cost_input_port().HasValue(context)
    x = np.concatenate([np.linspace(-2, 2, 5), np.full(5, 0.3)])
    context.SetContinuousState(x)
    np.testing.assert_allclose(
        system.EvalTimeDerivatives(context).CopyToVector(),
        _expected_derivatives(params, x, {**inp, "C": 0.0}), rtol=1e-12,
    )


def test_parent_signals_aggregate_as_documented():
    rng = np.random.default_rng(3)
    for aggregation in ("sequence", "competition"):
        system = ActivationDynamics(table_i_params(aggregation=aggregation))
        context = system.CreateDefaultContext()
        inp = _random_inputs(rng, 5)
        fix_inputs(system, context, **inp)
        u = rng.uniform(-2, 2, 5)
        context.SetContinuousState(np.concatenate([u, np.zeros(5)]))
        o = 1.0 / (1.0 + np.exp(-5.0 * u))
        g, r, p = system.GetOutputPort("signals").Eval(context)
        if aggregation == "sequence":
            assert g == inp["g"][-1]
            assert r == inp["r"].min()
        else:
            assert g == pytest.approx(np.sum(o * inp["g"]) / np.sum(o), rel=1e-9)
            assert r == inp["r"].max()
        assert p == pytest.approx(np.max(np.maximum(o, 1.0 - inp["r"]) * inp["p"]), rel=1e-12)


def test_a_child_switched_off_by_its_lost_responsibility_still_reports_its_error():
    # The falling book of Fig. 6: Pre-Grasp's error is high and its responsibility gone, so
    # Frontal has switched it off; the error must still reach Grasp Box. A later child that is
    # off but still responsible (Lift, waiting) reports nothing.
    system = ActivationDynamics(table_i_params(aggregation="sequence"))
    context = system.CreateDefaultContext()
    fix_inputs(system, context, a_AD=1.0, g=np.ones(5), r=np.array([0.0, 1, 1, 1, 1]),
               p=np.array([0.9, 0, 0, 0, 0.8]), C=0.0)
    off = np.full(5, -1.8)
    context.SetContinuousState(np.concatenate([off, np.zeros(5)]))
    assert system.GetOutputPort("signals").Eval(context)[2] == pytest.approx(0.9)
    fix_inputs(system, context, a_AD=1.0, g=np.ones(5), r=np.ones(5),
               p=np.array([0.9, 0, 0, 0, 0.8]), C=0.0)
    assert system.GetOutputPort("signals").Eval(context)[2] < 1e-3


def test_non_finite_input_stops_with_time_and_system_name():
    system = ActivationDynamics(table_i_params())
    system.set_name("frontal")
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    fix_inputs(system, context, a_AD=1.0, g=np.array([1, np.nan, 1, 1, 1]), r=1.0, p=0.0)
    with pytest.raises(SimulationDivergedError, match=r"t = 0 s: .*'frontal'"):
        simulator.AdvanceTo(0.1)


class FirstOrderProgress(LeafSystem):
    """A stand-in for MP progress: each goal distance decays while its MP is active,
    dg_i/dt = -a_i g_i / T_i, and holds still while it is not. Child i reports (g_i, 1, 0)
    on its output ``<name>.signals``."""

    def __init__(self, T, names):
        super().__init__()
        self._T = np.asarray(T, dtype=float)
        n = len(T)
        self.DeclareContinuousState(BasicVector(np.ones(n)))
        self._a = self.DeclareVectorInputPort("activation", n)
        for i, name in enumerate(names):
            self.DeclareVectorOutputPort(
                f"{name}.signals", 3, lambda c, out, i=i: out.SetFromVector(
                    [c.get_continuous_state_vector()[i], 1.0, 0.0]),
                prerequisites_of_calc={self.xc_ticket()},
            )

    def DoCalcTimeDerivatives(self, context, derivatives):
        g = context.get_continuous_state_vector().CopyToVector()
        derivatives.get_mutable_vector().SetFromVector(-self._a.Eval(context) * g / self._T)


def _on_off_times(t, y, threshold=0.5):
    above = y > threshold
    flips = np.flatnonzero(above[1:] != above[:-1]) + 1
    on = [t[k] for k in flips if above[k]]
    off = [t[k] for k in flips if not above[k]]
    return on, off


def test_table_i_sequence_emerges_from_the_dynamics():
    builder = DiagramBuilder()
    ad = builder.AddNamedSystem("frontal", ActivationDynamics(table_i_params()))
    progress = builder.AddNamedSystem(
        "mps", FirstOrderProgress([0.3, 0.3, 0.2, 0.3, 0.3], TABLE_I_NAMES))
    builder.Connect(ad.GetOutputPort("child_activation"), progress.get_input_port())
    for name in TABLE_I_NAMES:
        builder.Connect(progress.GetOutputPort(f"{name}.signals"),
                        ad.get_child_signals_input_port(name))
    # The only time-based input: the skill is activated at t = 0.5 s, as in Fig. 5.
    step = builder.AddSystem(_Step(0.5))
    builder.Connect(step.get_output_port(), ad.get_activation_input_port())
    log = builder.AddSystem(VectorLogSink(5, publish_period=0.002))
    builder.Connect(ad.GetOutputPort("child_activation"), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(8.0)
    data = log.FindLog(simulator.get_context())
    t, a = data.sample_times(), data.data()
    events = {name: _on_off_times(t, a[k]) for k, name in enumerate(TABLE_I_NAMES)}
    first_on = {name: ev[0][0] for name, ev in events.items()}
    # Pre-Grasp and Open first (together), then Grasp, then Close, then Lift.
    assert abs(first_on["pre_grasp"] - first_on["open"]) < 0.05
    assert first_on["pre_grasp"] > 0.5
    assert first_on["open"] < first_on["grasp"] < first_on["close"] < first_on["lift"]
    # Pre-Grasp switches off once Grasp is on; Open once Close is on; Grasp once Lift is on.
    assert first_on["grasp"] < events["pre_grasp"][1][0] < first_on["close"]
    assert first_on["close"] < events["open"][1][0]
    assert first_on["lift"] < events["grasp"][1][0]
    # Grasp and Close overlap (concurrency).
    assert events["grasp"][1][0] > first_on["close"]
    # Each MP comes on once; Close and Lift stay on at the end.
    assert all(len(ev[0]) == 1 for ev in events.values())
    assert a[3, -1] > 0.9 and a[4, -1] > 0.9


class _Step(LeafSystem):
    def __init__(self, t_on):
        super().__init__()
        self._t_on = t_on
        self.DeclareVectorOutputPort("y", 1, self._calc)

    def _calc(self, context, output):
        output.SetFromVector([1.0 if context.get_time() >= self._t_on else 0.0])


def test_network_fixed_points_and_linearize():
    system = ActivationDynamics(table_i_params())
    context = system.CreateDefaultContext()
    fix_inputs(system, context, a_AD=1.0, g=np.zeros(5), r=1.0, p=0.0)
    points = network_fixed_points(system, context, num_starts=100)
    stable = [p for p in points if p.stable]
    assert stable, "a network with self-excitation has stable fixed points"
    # The end state of the sequence (Close and Lift on, the others off) is one of them.
    final = [p for p in stable if np.array_equal(p.u > 0, [False, False, False, True, True])]
    assert len(final) == 1
    for p in points:
        work = context.Clone()
        work.SetContinuousState(p.x)
        assert np.max(np.abs(system.EvalTimeDerivatives(work).CopyToVector())) < 1e-9
        linear = Linearize(
            system, work,
            input_port_index=system.get_activation_input_port().get_index(),
            output_port_index=system.GetOutputPort("child_activation").get_index(),
        )
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(linear.A())),
                                   np.sort_complex(p.eigenvalues), atol=1e-9)
    # A saddle and a stable point are distinguished.
    assert any(not p.stable for p in points)


def test_decoupled_network_fixed_points_are_products_of_neuron_fixed_points():
    params = ActivationDynamicsParams(
        children=["a", "b"], W_i=[[W0, 0], [0, W0]], W_g=[[0, 0], [0, 0]], tau=[0.1, 0.2],
        w_e=1.0, w_r=0.0, w_p=0.0,
    )
    system = ActivationDynamics(params)
    context = system.CreateDefaultContext()
    fix_inputs(system, context, a_AD=0.3, g=0.0, r=1.0, p=0.0)
    points = network_fixed_points(system, context, num_starts=150)
    single = neuron_fixed_points(NeuronParams(), 0.3)
    expected = sorted((a.u, b.u) for a in single for b in single)
    np.testing.assert_allclose([tuple(p.u) for p in points], expected, atol=1e-8)
    for p in points:
        stable = [next(s.stable for s in single if abs(s.u - ui) < 1e-6) for ui in p.u]
        assert p.stable == all(stable)


BAD_PARAMS = [
    (dict(children=[]), "children: expected at least one child"),
    (dict(children=["a", "a", "b", "c", "d"]), r"children: expected unique names, \['a'\] repeat"),
    (dict(W_i=[[W0, 0], [0, W0]]), r"W_i: expected a 5x5 matrix .* got shape \(2, 2\)"),
    (dict(W_g=[[0] * 5] * 4), r"W_g: expected a 5x5 matrix .* got shape \(4, 5\)"),
    (dict(W_g=[[0, 0, float("nan"), 0, 0]] + [[0] * 5] * 4),
     r"W_g\[0\]\[2\]: expected a finite number, got nan"),
    (dict(W_i=[[1.0 if i == j == 2 else TABLE_I_W_I[i][j] for j in range(5)] for i in range(5)]),
     r"W_i\[2\]\[2\]: the diagonal of W_i is the self-excitation and must equal w0"),
    (dict(W_i=[["x"] * 5] * 5), "W_i: expected a 5x5 matrix of numbers"),
    (dict(tau=[0.1, 0.1]), "tau: expected 1 or 5 time constants"),
    (dict(tau=[0.1, 0.1, -0.1, 0.1, 0.1]), "tau: expected finite values > 0 s"),
    (dict(tau=[float("inf")]), "tau: expected finite values > 0 s"),
    (dict(h=0.2), "h: expected a resting level h < 0"),
    (dict(beta=0.0), "beta: expected beta > 0"),
    (dict(kappa=-1.0), "kappa: expected a value >= 0"),
    (dict(w_r=-4.0), "w_r: expected a value >= 0"),
    (dict(w_c=float("nan")), "w_c: expected a finite number"),
    (dict(cost_decay_time=0.0), "cost_decay_time: expected a time constant > 0 s"),
    (dict(cost_rise_time=-1.0), "cost_rise_time: expected a time constant > 0 s"),
    (dict(aggregation="max"), "aggregation: expected one of"),
    (dict(gate_children="yes"), "gate_children: expected true or false, got 'yes'"),
]


@pytest.mark.parametrize("change, message", BAD_PARAMS)
def test_bad_parameters_raise_one_clear_error(change, message):
    params = dataclasses.replace(table_i_params(), **change)
    with pytest.raises(ValueError, match="ActivationDynamicsParams." + message):
        ActivationDynamics(params)


def test_system_keeps_its_own_copy_of_the_parameters():
    params = table_i_params()
    system = ActivationDynamics(params)
    params.W_g[1][0] = -100.0
    assert system.params.W_g[1][0] == -0.8


def test_expression_instantiation_gives_the_float_system_equations():
    """ActivationDynamics_[Expression] runs the kernels as written: its derivatives and
    outputs, evaluated at random states and inputs, are the float system's to 1e-12."""
    from pydrake.symbolic import Expression

    from drake_hds.neural import ActivationDynamics_

    params = ActivationDynamicsParams(
        children=["a", "b", "c"],
        W_i=[[3.6, -2.0, -1.0], [0.5, 3.6, -2.0], [0.0, 0.0, 3.6]],
        W_g=[[0.0, 0.0, 0.0], [-3.0, 0.0, 0.0], [0.0, -3.0, 0.0]],
        tau=[0.1, 0.2, 0.15], kappa=0.3, w_c=4.0, aggregation="competition",
    )
    system = ActivationDynamics(params)
    symbolic = ActivationDynamics_[Expression](params)
    x_vars = [Variable(f"x{i}") for i in range(6)]
    in_vars = [Variable(f"in{i}") for i in range(11)]
    s_context = symbolic.CreateDefaultContext()
    s_context.SetContinuousState([Expression(v) for v in x_vars])
    symbolic.get_activation_input_port().FixValue(s_context, [Expression(in_vars[0])])
    for i in range(3):
        symbolic.get_child_signals_input_port(i).FixValue(
            s_context, [Expression(v) for v in in_vars[1 + 3 * i : 4 + 3 * i]])
    symbolic.get_predicted_cost_input_port().FixValue(s_context, [Expression(in_vars[10])])
    derivatives = symbolic.EvalTimeDerivatives(s_context).CopyToVector()
    names = ["child_activation", "signals", "potential", "cost_inhibition", "stimulus",
             "stimulus_terms"]
    outputs = np.concatenate([symbolic.GetOutputPort(k).Eval(s_context) for k in names])
    rng = np.random.default_rng(4)
    for _ in range(20):
        x = np.concatenate([rng.normal(0, 2, 3), rng.uniform(0, 1, 3)])
        u = rng.uniform(0, 1, 11)
        env = {**dict(zip(x_vars, x, strict=True)), **dict(zip(in_vars, u, strict=True))}
        context = system.CreateDefaultContext()
        context.SetContinuousState(x)
        fix_inputs(system, context, a_AD=u[0], g=u[1:10:3], r=u[2:10:3], p=u[3:10:3], C=u[10])
        np.testing.assert_allclose(
            [e.Evaluate(env) for e in derivatives],
            system.EvalTimeDerivatives(context).CopyToVector(), rtol=0, atol=1e-12)
        expected = np.concatenate([system.GetOutputPort(k).Eval(context) for k in names])
        np.testing.assert_allclose([e.Evaluate(env) for e in outputs], expected,
                                   rtol=0, atol=1e-12)


def test_a_discrete_step_is_the_exponential_euler_step_of_the_equations():
    """With time_step h the state after one update is z + phi(lambda h) dz/dt per element,
    lambda = 1/tau for u and the decay of the active branch of Eq. 11 for c; the update
    holds child_activation at the new state, which the port shows (and UpdateHeldOutputs
    recomputes at the state as it is), and signals follow the state."""
    params = table_i_params(kappa=0.1, w_c=4.0)
    rng = np.random.default_rng(11)
    h = 0.02
    system = ActivationDynamics(params)
    discrete = ActivationDynamics(params, time_step=h)
    assert discrete.num_continuous_states() == 0 and discrete.num_discrete_state_groups() == 2
    for _ in range(5):
        inp = _random_inputs(rng, 5)
        x = np.concatenate([rng.uniform(-3, 3, 5), rng.uniform(0, 1, 5)])
        context = system.CreateDefaultContext()
        fix_inputs(system, context, **inp)
        context.SetContinuousState(x)
        xdot = system.EvalTimeDerivatives(context).CopyToVector()
        o = 1.0 / (1.0 + np.exp(-5.0 * x[:5]))
        tau = np.array(params.tau)
        decay = np.where(o * inp["C"] > x[5:], 1 / params.cost_rise_time, 0.0) + 1.0
        rates = np.concatenate([1.0 / tau, decay / params.cost_decay_time])
        expected = x + (1.0 - np.exp(-rates * h)) / rates * xdot
        d_context = discrete.CreateDefaultContext()
        fix_inputs(discrete, d_context, **inp)
        discrete.SetStateVector(d_context, x)
        values = discrete.EvalUniquePeriodicDiscreteUpdate(d_context)
        updated = values.get_vector(0).CopyToVector()
        np.testing.assert_allclose(updated, expected, rtol=1e-12, atol=1e-14)
        # The held outputs: those of the continuous system at the new state.
        context.SetContinuousState(updated)
        d_context.SetDiscreteState(values)
        for port in ("child_activation", "signals"):
            np.testing.assert_allclose(discrete.GetOutputPort(port).Eval(d_context),
                                       system.GetOutputPort(port).Eval(context),
                                       rtol=1e-12, atol=1e-15, err_msg=port)
        context.SetContinuousState(x)
        discrete.SetStateVector(d_context, x)
        discrete.UpdateHeldOutputs(d_context)
        for port in ("child_activation", "signals"):
            np.testing.assert_allclose(discrete.GetOutputPort(port).Eval(d_context),
                                       system.GetOutputPort(port).Eval(context),
                                       rtol=1e-12, atol=1e-15, err_msg=port)


def test_discrete_steps_follow_the_continuous_solution():
    """At 1 ms and at a look-ahead's 20 ms the discrete network follows the continuous one
    (error-controlled RK3) through the Table I sequence's first switch."""
    params = table_i_params(w_c=4.0)
    inputs = dict(a_AD=1.0, g=np.array([0.0, 1.0, 0.0, 1.0, 1.0]), r=1.0, p=0.0, C=0.3)

    def run(time_step):
        system = ActivationDynamics(params, time_step=time_step)
        simulator = Simulator(system)
        context = simulator.get_mutable_context()
        fix_inputs(system, context, **inputs)
        if time_step == 0:
            simulator.get_mutable_integrator().set_target_accuracy(1e-9)
        simulator.AdvanceTo(1.0)
        return system.GetStateVector(context)

    reference = run(0.0)
    np.testing.assert_allclose(run(0.001), reference, atol=2e-3)
    np.testing.assert_allclose(run(0.02), reference, atol=5e-2)
