"""Spec fragments and the imitation of a sequence (drake_hds.learning, drake-hds learn).

The demonstrations are made by running Frontal's activation dynamics alone in a Drake
Simulator (continuous state, error-controlled integration), closed through a goal model in
which each child reaches its goal a fixed time after it comes on; the learner's own rollout
(Heun steps of 10 ms in numpy) is a separate computation of the same equations.
"""

import dataclasses
import json

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, Integrator, VectorLogSink

from drake_hds.cli import main
from drake_hds.learning import ChildTimes, goal_distance, load_demonstration, write_timeline
from drake_hds.learning import sequence as learning
from drake_hds.learning.demonstration import OFF_LEVEL, ON_LEVEL
from drake_hds.neural import ActivationDynamics
from drake_hds.outputs.events import hysteresis_events
from drake_hds.scenario import load_scenario, load_scenario_spec
from drake_hds.skills import load_skill_spec

SPEC = load_skill_spec("diagrams/grasp_box.yaml")
FRONTAL = SPEC.skills["Frontal"]
#: Seconds from a child's on to its goal in the demonstrations.
REACH = [1.0, 0.8, 0.6, 0.6, 1.0]


class _Reaching(LeafSystem):
    """Each child's (g, r, p): g by :func:`goal_distance` with the child's on and off as
    they happen (hysteresis 0.6 / 0.4, checked every 2 ms) and its goal REACH[i] after."""

    def __init__(self, n: int, reach):
        super().__init__()
        self.n, self.reach = n, list(reach)
        self.activation = self.DeclareVectorInputPort("child_activation", n)
        self.index = self.DeclareDiscreteState(
            np.concatenate([np.full(2 * n, np.inf), np.zeros(n)]))
        self.DeclarePeriodicDiscreteUpdateEvent(0.002, 0.0, self._update)
        for i in range(n):
            self.DeclareVectorOutputPort(f"signals{i}", 3,
                                         lambda c, o, i=i: o.SetFromVector(self._grp(c, i)))

    def _update(self, context, state):
        x = context.get_discrete_state(self.index).CopyToVector()
        a, t, n = self.activation.Eval(context), context.get_time(), self.n
        for i in range(n):
            if x[2 * n + i] == 0 and a[i] > ON_LEVEL:
                x[i], x[2 * n + i] = t, 1
            elif x[2 * n + i] == 1 and a[i] < OFF_LEVEL:
                x[n + i], x[2 * n + i] = t, 2
        state.set_value(self.index, x)

    def _grp(self, context, i):
        x = context.get_discrete_state(self.index).CopyToVector()
        on, off = x[i], x[self.n + i]
        if not np.isfinite(on):
            return [1.0, 1.0, 0.0]
        times = ChildTimes(on=on, off=off if np.isfinite(off) else None, goal=on + self.reach[i])
        return [float(goal_distance(np.array([context.get_time()]), times)[0]), 1.0, 0.0]


def demonstrate(params, duration: float = 5.0) -> dict:
    """child -> ChildTimes of the activation dynamics ``params`` run alone, closed through
    the goal model."""
    builder = DiagramBuilder()
    ad = builder.AddSystem(ActivationDynamics(params))
    reaching = builder.AddSystem(_Reaching(params.num_neurons, REACH))
    source = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(source.get_output_port(), ad.get_activation_input_port())
    builder.Connect(ad.get_child_activation_output_port(), reaching.activation)
    for i in range(params.num_neurons):
        builder.Connect(reaching.get_output_port(i), ad.get_child_signals_input_port(i))
    log = builder.AddSystem(VectorLogSink(params.num_neurons, 0.001))
    builder.Connect(ad.get_child_activation_output_port(), log.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.get_mutable_integrator().set_target_accuracy(1e-6)
    simulator.AdvanceTo(duration)
    data = log.FindLog(simulator.get_context())
    times = {}
    for i, child in enumerate(params.children):
        events = hysteresis_events(data.sample_times(), data.data()[i])
        on = events["on"][0]
        off = next((t for t in events["off"] if t > on), None)
        times[child] = ChildTimes(on=on, off=off, goal=on + REACH[i])
    return times


def perturbed_frontal(seed: int = 4):
    """Frontal with every weight compile sets changed by 20 to 30 % (seeded), and tau by
    +20 %."""
    rng = np.random.default_rng(seed)
    W_i, W_g = np.array(FRONTAL.W_i), np.array(FRONTAL.W_g)
    mask = (W_i != 0) & ~np.eye(len(W_i), dtype=bool)
    W_i[mask] *= 1 + rng.choice([-1, 1], mask.sum()) * rng.uniform(0.2, 0.3, mask.sum())
    goals = W_g != 0
    W_g[goals] *= 1 + rng.choice([-1, 1], goals.sum()) * rng.uniform(0.2, 0.3, goals.sum())
    return dataclasses.replace(FRONTAL, W_i=W_i.tolist(), W_g=W_g.tolist(), tau=[0.18])


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------------- spec fragments


def test_compiled_fragment_merged_by_simulate_gives_the_shipped_weights(tmp_path, capsys):
    fragment = tmp_path / "frontal.yaml"
    code, _, _ = run(["compile", "frontal.yaml", "--out", str(fragment)], capsys)
    assert code == 0
    scenario = load_scenario("undisturbed", [f"spec_fragments=[{fragment}]"])
    merged = load_scenario_spec(scenario).skills["Frontal"]
    assert merged == FRONTAL
    # A fragment replaces only the keys it names.
    tau = tmp_path / "tau.yaml"
    tau.write_text("skills:\n  Frontal: {tau: [0.2]}\n")
    spec = load_skill_spec("diagrams/grasp_box.yaml", fragments=[tau])
    assert spec.skills["Frontal"].tau == [0.2]
    assert spec.skills["Frontal"].W_i == FRONTAL.W_i
    assert spec.skills["Top"] == SPEC.skills["Top"]


def test_scenario_fragments_are_read_beside_the_scenario_file(tmp_path, monkeypatch):
    (tmp_path / "slow.yaml").write_text("skills:\n  Frontal: {tau: [0.3]}\n")
    scenario_file = tmp_path / "s.yaml"
    base = load_scenario("undisturbed")
    scenario_file.write_text(f"scene: {base.scene}\nspec_fragments: [slow.yaml]\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    scenario = load_scenario(str(scenario_file))
    assert load_scenario_spec(scenario).skills["Frontal"].tau == [0.3]


def test_a_sweep_s_trials_carry_the_fragment(tmp_path, monkeypatch):
    from drake_hds._yaml import load_typed
    from drake_hds.scenario import Scenario
    from drake_hds.sweep.plan import make_plan

    (tmp_path / "slow.yaml").write_text("skills:\n  Frontal: {tau: [0.3]}\n")
    monkeypatch.chdir(tmp_path)
    plan = make_plan("undisturbed", trials=1, vary=[], overrides=["spec_fragments=[slow.yaml]"],
                     seed=0, compare=None)
    (trial,) = plan.trial_runs(0, [None])
    # The trial's scenario, as a worker loads it, from another directory.
    monkeypatch.chdir(tmp_path.parent)
    scenario = load_typed(Scenario, data=trial.scenario_yaml, where="trial scenario")
    assert load_scenario_spec(scenario).skills["Frontal"].tau == [0.3]


@pytest.mark.parametrize("text, message", [
    ("root: Top\n", "root: unknown key"),
    ("skills:\n  Frontal: {tau: x}\n", "skills.Frontal.tau: expected a list"),
    ("skills:\n  Frontal: [1, 2]\n", "skills.Frontal: expected a mapping"),
    ("skills:\n  Frontal: {W_i: [[1]]}\n", "skills.Frontal.W_i: expected a 5x5 matrix"),
])
def test_a_bad_fragment_is_one_line_naming_the_fragment_and_key(tmp_path, capsys, text,
                                                                 message):
    fragment = tmp_path / "bad.yaml"
    fragment.write_text(text)
    code, _, err = run(["simulate", "undisturbed", "--fragment", str(fragment),
                        "--out", str(tmp_path / "out")], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert str(fragment) in err and message in err, err
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------- the demonstration files


def test_goal_model_and_csv_timeline_match_the_yaml(tmp_path):
    times = ChildTimes(on=1.0, off=2.0, goal=1.5)
    t = np.array([0.5, 1.1, 1.35, 1.5, 1.9, 2.125, 2.5])
    # 1 until approach_time 0.3 s before the goal, 0 at it, back to 1 over 0.25 s after off.
    np.testing.assert_allclose(goal_distance(t, times), [1, 1, 0.5, 0, 0, 0.5, 1], atol=1e-12)
    yaml_file, csv_file = tmp_path / "d.yaml", tmp_path / "d.csv"
    demo_times = {c: ChildTimes(on=0.1 + k, off=None if k > 2 else 0.9 + k, goal=0.5 + k)
                  for k, c in enumerate(FRONTAL.children)}
    write_timeline(yaml_file, demo_times, skill="Frontal", duration=6.0)
    rows = ["# a comment", "child,on,off,goal"] + [
        f"{c},{e.on},{'' if e.off is None else e.off},{e.goal}" for c, e in demo_times.items()]
    csv_file.write_text("\n".join(rows) + "\n")
    a = load_demonstration(yaml_file, FRONTAL.children, skill="Frontal")
    b = load_demonstration(csv_file, FRONTAL.children, skill="Frontal")
    assert a.times == b.times == demo_times
    np.testing.assert_allclose(a.g[:, : b.t.size], b.g[:, : a.t.size], atol=1e-12)


def test_event_time_gradient_matches_finite_differences(tmp_path):
    path = tmp_path / "demo.yaml"
    write_timeline(path, demonstrate(FRONTAL, duration=4.0), skill="Frontal", duration=4.0)
    demo = learning.on_grid(load_demonstration(path, FRONTAL.children, skill="Frontal"), 0.01)
    relations, base = learning.initial_params(FRONTAL, demo, skill="Frontal")
    layout = learning._layout(base)
    theta = layout.vector(base)
    key = ("Fingers-Close", "on")
    exact = learning.event_times(demo, learning.rollout(
        InitializeAutoDiff(theta).reshape(-1), layout, base, demo))[key]
    gradient = ExtractGradient(np.array([exact])).reshape(-1)
    for k in range(theta.size):
        step = 1e-5 * max(1.0, abs(theta[k]))
        values = []
        for sign in (1, -1):
            shifted = theta.copy()
            shifted[k] += sign * step
            values.append(learning.event_times(demo, learning.rollout(
                shifted, layout, base, demo))[key])
        assert gradient[k] == pytest.approx((values[0] - values[1]) / (2 * step),
                                            rel=1e-3, abs=1e-6)


# --------------------------------------------------------------------------- learn sequence


def test_learning_recovers_a_perturbed_frontal_within_20_ms(tmp_path, capsys):
    perturbed = perturbed_frontal()
    demo_times = demonstrate(perturbed)
    # The demonstration differs from what compile's weights do by more than the tolerance.
    compiled_times = demonstrate(FRONTAL)
    assert max(abs(demo_times[c].on - compiled_times[c].on) for c in demo_times) > 0.05
    demo = tmp_path / "demo.yaml"
    write_timeline(demo, demo_times, skill="Frontal", duration=5.0)
    out = tmp_path / "learned.yaml"
    code, stdout, err = run(["learn", "sequence", str(demo), "--spec", "grasp_box.yaml",
                             "--skill", "Frontal", "--out", str(out), "--iterations", "60"],
                            capsys)
    assert code == 0, err
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["certified"] and out.with_suffix(".png").stat().st_size > 10_000
    # Every demonstrated event, learned within 20 ms, checked in an independent run of the
    # learned parameters: the Drake Simulator with the fragment merged over the spec.
    learned = load_skill_spec("diagrams/grasp_box.yaml", fragments=[out]).skills["Frontal"]
    replay = demonstrate(learned)
    for child, e in demo_times.items():
        assert replay[child].on == pytest.approx(e.on, abs=0.02), child
        if e.off is None:
            assert replay[child].off is None, child
        else:
            assert replay[child].off == pytest.approx(e.off, abs=0.02), child
    assert report["max_abs_error"] < 0.02
    assert report["walk"]["smallest_margin"]["margin"] >= 0.2
    # Inhibitions stay inhibitions, waits stay waits.
    assert np.all(np.array(learned.W_i)[~np.eye(5, dtype=bool)] <= 0)
    assert np.all(np.array(learned.W_g) <= 0)


def test_another_order_is_learned_and_certified(tmp_path, capsys):
    demo = tmp_path / "open_first.yaml"
    demo.write_text(
        "skill: Frontal\n"
        "children:\n"
        "  Fingers-Open:  {on: 0.1, goal: 0.6, off: 3.1}\n"
        "  Pre-Grasp:     {on: 0.75, goal: 1.8, off: 2.1}\n"
        "  Grasp:         {on: 1.95, goal: 2.8, off: 3.8}\n"
        "  Fingers-Close: {on: 2.95, goal: 3.5}\n"
        "  Lift:          {on: 3.65}\n")
    out = tmp_path / "learned.yaml"
    code, _, err = run(["learn", "sequence", str(demo), "--spec", "grasp_box.yaml", "--skill",
                        "Frontal", "--out", str(out), "--iterations", "60"], capsys)
    assert code == 0, err
    report = json.loads(out.with_suffix(".json").read_text())
    assert "Pre-Grasp starts when Fingers-Open reaches its goal" in report["relations"]
    assert report["max_abs_error"] < 0.02
    order = [e for stage in report["walk"]["order"] for e in stage]
    assert order.index("Fingers-Open on") < order.index("Pre-Grasp on")


def test_an_order_that_cannot_be_realised_is_refused_in_one_line(tmp_path, capsys):
    # Grasp starts with nothing reached and nothing before it: compile puts it at stage 0,
    # with Fingers-Open, which the demonstration starts later.
    demo = tmp_path / "late.yaml"
    demo.write_text(
        "children:\n"
        "  Pre-Grasp:     {on: 0.1, goal: 0.9, off: 2.0}\n"
        "  Grasp:         {on: 0.1, goal: 1.5}\n"
        "  Fingers-Open:  {on: 1.0, goal: 1.3, off: 1.6}\n"
        "  Fingers-Close: {on: 1.4, goal: 1.9}\n"
        "  Lift:          {on: 2.0}\n")
    out = tmp_path / "learned.yaml"
    code, _, err = run(["learn", "sequence", str(demo), "--spec", "grasp_box.yaml", "--skill",
                        "Frontal", "--out", str(out)], capsys)
    assert code == 1
    refused = [line for line in err.splitlines() if line.startswith("refused:")]
    assert refused and not out.exists()
    assert len(err.strip().splitlines()) <= 3, err


@pytest.mark.parametrize("text, key", [
    ("children:\n  Pre-Grasp: {on: 0.1}\n", "children: expected the children of Frontal"),
    ("children:\n  Pre-Grasp: {on: 1.0, off: 0.5}\n  Grasp: {on: 1}\n  Fingers-Open: {on: 1}\n"
     "  Fingers-Close: {on: 1}\n  Lift: {on: 1}\n", "children.Pre-Grasp.off: expected a time"),
    ("children: [1, 2\n", "not valid YAML"),
    ("skill: Top\nchildren: {}\n", "skill: the timeline demonstrates 'Top'"),
])
def test_bad_demonstrations_are_one_line_exit_2(tmp_path, capsys, text, key):
    demo = tmp_path / "demo.yaml"
    demo.write_text(text)
    code, _, err = run(["learn", "sequence", str(demo), "--spec", "grasp_box.yaml", "--skill",
                        "Frontal", "--out", str(tmp_path / "o.yaml")], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and str(demo) in err and key in err, err


def test_an_unknown_skill_is_one_line_exit_2(tmp_path, capsys):
    code, _, err = run(["learn", "sequence", "open_first.yaml", "--spec", "grasp_box.yaml",
                        "--skill", "Nope", "--out", str(tmp_path / "o.yaml")], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "--skill Nope: not a skill" in err


# -------------------------------------------------------------------------- learn primitive


def simulate_dmp(config, y0, t_final):
    """(times, y (n, T)) of the DMP alone driving an Integrator (y' = ydot_des), responsible
    everywhere (alone it has no plant whose reach a !ReachResponsibility would measure)."""
    import dataclasses

    from drake_hds.primitives import ConstantResponsibility, DmpPrimitive, connect_task_state

    config = dataclasses.replace(config, responsibility=ConstantResponsibility())
    builder = DiagramBuilder()
    dmp = builder.AddSystem(DmpPrimitive(config))
    plant = builder.AddSystem(Integrator(dmp.num_y))
    source = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(source.get_output_port(), dmp.get_activation_input_port())
    builder.Connect(dmp.get_task_command_output_port(), plant.get_input_port())
    connect_task_state(builder, y=plant.get_output_port(),
                       ydot=dmp.get_task_command_output_port(), primitive=dmp)
    log = builder.AddSystem(VectorLogSink(dmp.num_y, publish_period=0.0025))
    builder.Connect(plant.get_output_port(), log.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    context = simulator.get_mutable_context()
    plant.set_integral_value(plant.GetMyMutableContextFromRoot(context), np.asarray(y0))
    simulator.AdvanceTo(t_final)
    data = log.FindLog(context)
    return data.sample_times(), data.data()


def learned_part(fragment, name="Pre-Grasp"):
    spec = load_skill_spec("diagrams/grasp_box.yaml", fragments=[fragment])
    return spec.primitives[name].parts[0].primitive


def test_learned_primitive_reproduces_a_csv_reach_within_1_cm(tmp_path, capsys):
    t = np.linspace(0.0, 1.2, 301)
    s = t / t[-1]
    smooth = 10 * s**3 - 15 * s**4 + 6 * s**5
    start, goal = np.array([-0.45, 0.35, 0.33]), np.array([-0.12, 0.0, 0.0])
    path = start + np.outer(smooth, goal - start)
    path[:, 2] += 0.08 * np.sin(np.pi * s) ** 2  # over the top, not a straight line
    demo = tmp_path / "reach.csv"
    demo.write_text("t,x,y,z\n" + "\n".join(
        f"{a},{b[0]},{b[1]},{b[2]}" for a, b in zip(t, path, strict=True)) + "\n")
    out = tmp_path / "pre_grasp.yaml"
    code, _, err = run(["learn", "primitive", str(demo), "--coordinate", "Pre-Grasp.position",
                        "--out", str(out)], capsys)
    assert code == 0, err
    config = learned_part(out)
    assert type(config).__name__ == "DmpConfig"
    # The fragment keeps the part's other settings and the primitive's other parts.
    original = SPEC.primitives["Pre-Grasp"]
    spec = load_skill_spec("diagrams/grasp_box.yaml", fragments=[out])
    assert spec.primitives["Pre-Grasp"].parts[1] == original.parts[1]
    assert config.goal_range == original.parts[0].primitive.goal_range
    times, y = simulate_dmp(config, path[0], t[-1])
    reproduced = np.array([np.interp(t, times, row) for row in y]).T
    assert np.max(np.linalg.norm(reproduced - path, axis=1)) < 0.01


@pytest.fixture(scope="module")
def undisturbed_run(tmp_path_factory):
    """signals.npz of `simulate undisturbed` up to just after the lift starts."""
    run_dir = tmp_path_factory.mktemp("run")
    main(["simulate", "undisturbed", "--set", "duration=3.8", "--no-progress", "--out",
          str(run_dir)])
    signals = run_dir / "signals.npz"
    assert signals.is_file()
    return signals


@pytest.mark.slow
def test_learning_from_a_run_s_signals_reproduces_its_events(undisturbed_run, tmp_path,
                                                             capsys):
    out = tmp_path / "learned.yaml"
    code, _, err = run(["learn", "sequence", str(undisturbed_run), "--spec", "grasp_box.yaml",
                        "--skill", "Frontal", "--out", str(out), "--iterations", "60"], capsys)
    assert code == 0, err
    report = json.loads(out.with_suffix(".json").read_text())
    data = np.load(undisturbed_run)
    for i, child in enumerate(FRONTAL.children):
        events = hysteresis_events(data["t"], data["Frontal.child_activation"][i])
        learned = {e["event"]: e["learned"] for e in report["events"] if e["child"] == child}
        assert learned["on"] == pytest.approx(events["on"][0] - data["t"][0], abs=0.02)
        if events["off"]:
            assert learned["off"] == pytest.approx(events["off"][0] - data["t"][0], abs=0.02)
    # The relations read from the run are Table I's goal waits.
    for relation in ("Grasp starts when Pre-Grasp and Fingers-Open reach their goals",
                     "Fingers-Close starts when Grasp reaches its goal",
                     "Lift starts when Fingers-Close reaches its goal"):
        assert relation in report["relations"]


@pytest.mark.slow
def test_learned_primitive_reproduces_a_run_s_hand_path_within_1_cm(undisturbed_run, tmp_path,
                                                                    capsys):
    from pydrake.systems.framework import DiagramBuilder as Builder

    from drake_hds.robot import add_robot_scene
    from drake_hds.scenario import default_scene

    signals = undisturbed_run
    out = tmp_path / "pre_grasp.yaml"
    code, _, err = run(["learn", "primitive", str(signals), "--coordinate",
                        "Pre-Grasp.position", "--out", str(out)], capsys)
    assert code == 0, err
    # The demonstrated path, by forward kinematics of the logged state computed here: the
    # grasp frame's position in the book's frame from Pre-Grasp's onset (its activation last
    # below 0.05 before its on event) to its off.
    data = np.load(signals)
    t, activation = data["t"], data["Pre-Grasp.activation"]
    events = hysteresis_events(t, activation)
    on = events["on"][0]
    off = next((x for x in events["off"] if x > on), t[-1])
    onset = t[np.flatnonzero((t < on) & (activation < 0.05))[-1]]
    window = (t >= onset) & (t <= off)
    robot = add_robot_scene(Builder(), scene=default_scene())
    plant = robot.plant
    context = plant.CreateDefaultContext()
    hand = plant.GetFrameByName("bh_grasp_frame")
    body = plant.GetBodyByName("book").body_frame()
    path = []
    for x in data["plant.state"][:, window].T:
        plant.SetPositionsAndVelocities(context, x)
        path.append(plant.CalcRelativeTransform(context, body, hand).translation())
    path = np.array(path)
    times = t[window] - t[window][0]
    assert np.linalg.norm(path[-1] - path[0]) > 0.2  # a reach, not a rest
    sim_t, y = simulate_dmp(learned_part(out), path[0], times[-1])
    reproduced = np.array([np.interp(times, sim_t, row) for row in y]).T
    assert np.max(np.linalg.norm(reproduced - path, axis=1)) < 0.01


@pytest.mark.parametrize("args, message", [
    (["--coordinate", "Nope.position"], "--coordinate Nope.position: expected"),
    (["--coordinate", "Pre-Grasp.orientation"], "an orientation coordinate"),
    (["--coordinate", "Pre-Grasp.position"], "line 1: expected a header t and 3 columns"),
])
def test_bad_primitive_input_is_one_line_exit_2(tmp_path, capsys, args, message):
    demo = tmp_path / "reach.csv"
    demo.write_text("t,x\n0,1\n1,2\n2,3\n")
    code, _, err = run(["learn", "primitive", str(demo), *args, "--out",
                        str(tmp_path / "o.yaml")], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and message in err, err
