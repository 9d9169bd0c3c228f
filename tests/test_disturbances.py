"""Disturbances that change a physical parameter: FrictionChange, in files, in the diagram and
in a run."""

import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.framework import EventStatus

from drake_hds.disturbances import FrictionChange, Push, advance_with_changes
from drake_hds.errors import InputError
from drake_hds.scenario import build_scenario_diagram, load_scenario, make_simulator

SLIPPERY_HAND = "!FrictionChange {model: hand, body: '', start: 0.003, duration: 0.003, mu: 0.05}"


def test_friction_change_is_a_tagged_disturbance():
    scenario = load_scenario("undisturbed", [
        f"disturbances=[{{body: book, force: [1, 0, 0]}}, {SLIPPERY_HAND}]"
    ])
    push, change = scenario.disturbances
    assert isinstance(push, Push) and isinstance(change, FrictionChange)
    assert (change.model, change.body, change.mu) == ("hand", "", 0.05)


@pytest.mark.parametrize(
    "item, message",
    [
        # Untagged items are pushes, which have no friction.
        ("{body: book, mu: 0.1}", r"disturbances\[0\]\.mu: unknown key"),
        ("!FrictionChange {body: book, mu: 0}",
         r"disturbances\[0\]\.mu: expected a finite friction coefficient > 0, got 0"),
        ("!FrictionChange {body: book, start: -1}",
         r"disturbances\[0\]\.start: expected a finite time >= 0 s"),
        ("!Wind {body: book}", r"disturbances\[0\]: expected one of the tags"),
    ],
)
def test_bad_friction_change_is_one_input_error(item, message):
    with pytest.raises(InputError, match=message):
        load_scenario("undisturbed", [f"disturbances=[{item}]"])


@pytest.mark.parametrize(
    "item, message",
    [
        ("!FrictionChange {body: cover}", r"disturbances\[1\]\.body: no body named 'cover'"),
        ("!FrictionChange {body: ''}", r"disturbances\[1\]\.body: expected a body name"),
        ("!FrictionChange {model: glove, body: ''}",
         r"disturbances\[1\]\.model: no model instance named 'glove'"),
    ],
)
def test_unknown_friction_change_body_is_named_when_built(item, message):
    """Bodies are known once the scene is built; the error names the item by its place in the
    list, after a push."""
    scenario = load_scenario("undisturbed", [
        f"disturbances=[{{body: book, force: [0, 1, 0]}}, {item}]", "predictor.enabled=false"
    ])
    with pytest.raises(InputError, match=message):
        build_scenario_diagram(scenario, log_signals=False)


def _friction(built, context, geometry_id) -> float:
    scene_graph = built.scene.scene_graph
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    props = query.inspector().GetProximityProperties(geometry_id)
    return props.GetProperty("material", "coulomb_friction").dynamic_friction()


def test_friction_change_holds_for_its_window_only():
    """The hand's geometries get mu during [start, start + duration) and their own friction
    before and after; other bodies keep theirs."""
    scenario = load_scenario("undisturbed", [
        f"disturbances=[{SLIPPERY_HAND}]", "predictor.enabled=false", "duration=0.01",
        "activation_time=.inf"
    ])
    built = build_scenario_diagram(scenario, log_signals=False)
    plant = built.scene.plant
    finger = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("bh_finger3_distal"))[0]
    book = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("book"))[0]
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    own, book_own = _friction(built, context, finger), _friction(built, context, book)
    assert own == pytest.approx(1.0)
    seen = []
    for t in (0.002, 0.004, 0.0055, 0.008):
        advance_with_changes(simulator, t, built.friction_changes)
        seen.append(_friction(built, context, finger))
        assert _friction(built, context, book) == book_own
    assert seen == pytest.approx([own, 0.05, 0.05, own])


def test_friction_change_holds_when_the_run_starts_within_its_window():
    scenario = load_scenario("undisturbed", [
        f"disturbances=[{SLIPPERY_HAND}]", "predictor.enabled=false", "duration=0.01",
        "activation_time=.inf"
    ])
    built = build_scenario_diagram(scenario, log_signals=False)
    plant = built.scene.plant
    finger = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("bh_finger3_distal"))[0]
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    context.SetTime(0.004)
    simulator.Initialize()
    advance_with_changes(simulator, 0.005, built.friction_changes)
    assert _friction(built, context, finger) == pytest.approx(0.05)
    advance_with_changes(simulator, 0.007, built.friction_changes)
    assert _friction(built, context, finger) == pytest.approx(1.0)


@pytest.mark.slow
def test_slippery_fingers_drop_the_book_and_the_sequence_re_enters(tmp_path):
    """The finger pads lose their friction for 0.5 s while Lift holds the book 16 cm up: the
    book slides out of the closed hand. The grasping force vanishes, Fingers-Close's prediction
    error rises and inhibits it (paper Section IV-B), Lift loses its precondition, and the
    sequence re-enters at its start: Pre-Grasp and Fingers-Open come on again."""
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "simulate", "undisturbed", "--out", str(out),
         "--no-progress", "--set", "predictor.enabled=false", "--set", "duration=6.5",
         "--set", "disturbances=[!FrictionChange {model: hand, body: '', start: 5.0, "
         "duration: 0.5, mu: 0.05}]"],
        capture_output=True, text=True, check=False, timeout=900,
    )
    summary = json.loads((out / "summary.json").read_text())
    assert result.returncode == 1, result.stderr  # the book is on the table at the end
    assert summary["dropped"] is True and summary["outcome"] == "dropped"
    events = summary["events"]
    t_lift = events["Lift"]["on"][0]
    assert t_lift < 5.0
    t_close_off = events["Fingers-Close"]["off"][0]
    assert 5.0 < t_close_off < 5.6
    for name in ("Pre-Grasp", "Fingers-Open"):
        assert len(events[name]["on"]) == 2 and events[name]["on"][1] > t_close_off, name
    assert events["Lift"]["off"] and events["Lift"]["off"][0] > t_close_off
    # Stages re-entered, but the run ends before the hand closes on the book again.
    assert summary["reentry_count"] >= 2 and summary["regrasp_count"] == 0
    assert 0.0 < summary["reaction_time"] < 1.0
    signals = np.load(out / "signals.npz")
    t, p = signals["t"], signals["Fingers-Close.p"]
    assert p[(t > 5.0) & (t < t_close_off)].max() == pytest.approx(1.0)


# ---------------------------------------------------------------- windows after an event

def test_trigger_records_the_first_step_at_the_level_and_keeps_it():
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_hds.disturbances import DisturbanceTrigger

    builder = DiagramBuilder()
    # Rises through 0.5 at t = 0.0125 s, falls back below it at 0.03 s.
    a = PiecewisePolynomial.FirstOrderHold([0.0, 0.025, 0.03, 0.04], [[0.0, 1.0, 0.2, 0.2]])
    source = builder.AddSystem(TrajectorySource(a))
    never = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.array([[0.49]]))))
    trigger = builder.AddSystem(DisturbanceTrigger(["Lift", "Close"], period=0.001))
    builder.Connect(source.get_output_port(), trigger.GetInputPort("Lift"))
    builder.Connect(never.get_output_port(), trigger.GetInputPort("Close"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = trigger.GetMyContextFromRoot(simulator.get_context())
    simulator.AdvanceTo(0.012)
    assert trigger.TriggerTimes(context) == {"Lift": None, "Close": None}
    simulator.AdvanceTo(0.04)
    times = trigger.TriggerTimes(context)
    assert times["Lift"] == pytest.approx(0.013) and times["Close"] is None
    assert trigger.GetOutputPort("trigger_times").Eval(context)[0] == pytest.approx(0.013)


def test_resolve_gives_absolute_starts_and_drops_what_never_fired():
    from drake_hds.disturbances import resolve_disturbances

    fixed = Push(start=1.0)
    after_lift = FrictionChange(body="book", start=0.2, after="Lift")
    after_close = Push(start=0.1, after="Fingers-Close")
    resolved = resolve_disturbances([fixed, after_lift, after_close],
                                    {"Lift": 3.0, "Fingers-Close": None})
    assert resolved[0] is fixed
    assert len(resolved) == 2
    assert resolved[1].start == pytest.approx(3.2) and resolved[1].after == ""
    assert after_lift.start == 0.2  # the scenario's own item is left alone


def _start(built, simulator):
    """Initializes the run as simulate() does: the start state, then the simulator."""
    from drake_hds.scenario import initialize_context

    context = simulator.get_mutable_context()
    initialize_context(built.scenario, built.scene, context)
    simulator.Initialize()
    return context


@pytest.mark.parametrize("time_step, after, steps", [
    (None, "Grasp-Box", 30), (0.0, "Grasp-Box", 30), (None, "Pre-Grasp", 400)])
def test_push_after_an_event_acts_for_its_window_from_the_trigger(time_step, after, steps):
    """Pushed 0.002 s after the trigger fired, for 0.003 s. The root comes on at 0.004 s
    (the activation time); Pre-Grasp, Frontal's first stage, about 0.38 s later."""
    scenario = load_scenario("undisturbed", [
        f"disturbances=[{{body: book, after: {after}, start: 0.002, duration: 0.003, "
        "force: [0, 1, 0]}]", "predictor.enabled=false", "activation_time=0.004",
        f"duration={steps * 0.001}",
        f"hierarchy_time_step={'null' if time_step is None else time_step}"])
    built = build_scenario_diagram(scenario, log_signals=False)
    pushes = built.diagram.GetSubsystemByName("disturbances")
    simulator = make_simulator(built)
    context = _start(built, simulator)
    active = []
    for k in range(1, steps + 1):
        simulator.AdvanceTo(k * 0.001)
        forces = pushes.GetOutputPort("applied_spatial_force").Eval(
            pushes.GetMyContextFromRoot(context))
        active.append(len(forces))
    fired = built.trigger.TriggerTimes(built.trigger.GetMyContextFromRoot(context))[after]
    assert fired is not None and fired >= 0.004 - 1e-12
    if after == "Grasp-Box":
        assert fired == pytest.approx(0.004)
    # The push holds on [fired + 0.002, fired + 0.005): three plant steps.
    k0 = int(round((fired + 0.002) / 0.001))
    assert active == [int(k0 <= k < k0 + 3) for k in range(1, steps + 1)]
    [push] = built.disturbances(context)
    assert push.start == pytest.approx(fired + 0.002) and push.after == ""


def _built_with_slippery_hand_after_the_root(start: float, activation_time: float):
    """A short undisturbed run whose hand turns slippery ``start`` after the root came on,
    for 0.003 s."""
    scenario = load_scenario("undisturbed", [
        "disturbances=[!FrictionChange {model: hand, body: '', after: Grasp-Box, "
        f"start: {start}, duration: 0.003, mu: 0.05}}]",
        "predictor.enabled=false", f"activation_time={activation_time}", "duration=0.02"])
    return build_scenario_diagram(scenario, log_signals=False)


def test_friction_change_after_an_event_holds_for_its_window_from_the_trigger():
    built = _built_with_slippery_hand_after_the_root(0.002, 0.004)
    plant = built.scene.plant
    finger = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("bh_finger3_distal"))[0]
    simulator = make_simulator(built)
    context = _start(built, simulator)
    seen = []
    for t in (0.005, 0.0065, 0.0085, 0.0095, 0.012):
        advance_with_changes(simulator, t, built.friction_changes)
        seen.append(_friction(built, context, finger))
    # Applied at the first plant step at or after each boundary (0.006 s and 0.009 s).
    assert seen == pytest.approx([1.0, 0.05, 0.05, 1.0, 1.0])
    assert simulator.get_monitor() is None  # the monitor it added is gone


def test_a_trigger_keeps_the_simulators_own_monitor():
    built = _built_with_slippery_hand_after_the_root(0.0, 0.002)
    simulator = make_simulator(built)
    calls = []

    def own(root_context):
        calls.append(root_context.get_time())
        return EventStatus.Succeeded()

    simulator.set_monitor(own)
    _start(built, simulator)
    advance_with_changes(simulator, 0.01, built.friction_changes)
    assert len(calls) >= 10 and calls[-1] == pytest.approx(0.01)
    assert simulator.get_monitor() is not None


@pytest.mark.parametrize(
    "item, message",
    [
        ("{body: book, after: Lfit, force: [0, 1, 0]}",
         r"disturbances\[0\]\.after: expected \"\" or a primitive or skill of grasp_box\.yaml"),
        ("!FrictionChange {body: book, after: 3}",
         r"disturbances\[0\]\.after: expected a string, got 3"),
    ],
)
def test_bad_trigger_is_one_input_error(item, message):
    with pytest.raises(InputError, match=message):
        scenario = load_scenario("undisturbed", [f"disturbances=[{item}]",
                                                 "predictor.enabled=false"])
        build_scenario_diagram(scenario, log_signals=False)


def test_summary_times_a_triggered_disturbance_from_the_run(tmp_path):
    """disturbance_time is when the push happened: 0.1 s after the root came on at 0.5 s; a
    push after Lift, which never comes on in 0.7 s, did not happen."""
    from drake_hds.scenario import run_scenario

    scenario = load_scenario("undisturbed", [
        "disturbances=[{body: book, after: Grasp-Box, start: 0.1, duration: 0.05, "
        "force: [0, 0.1, 0]}, {body: book, after: Lift, start: 0.0, force: [0, 0.1, 0]}]",
        "predictor.enabled=false", "duration=0.7"])
    summary = run_scenario(scenario, out_dir=tmp_path, progress=False)
    assert summary["disturbance_time"] == pytest.approx(0.6)
    [window] = summary["disturbance_windows"]
    assert window == pytest.approx([0.6, 0.65])
    assert (tmp_path / "activations.png").is_file()
    assert json.loads((tmp_path / "summary.json").read_text())["disturbance_time"] == \
        pytest.approx(0.6)


def test_bench_refuses_a_triggered_disturbance():
    from drake_hds.bench import run_bench

    scenario = load_scenario("undisturbed", [
        "disturbances=[{body: book, after: Lift, start: 0.1, force: [0, 1, 0]}]",
        "predictor.enabled=false"])
    with pytest.raises(InputError, match=r"bench: disturbances\[0\]\.after: expected \"\""):
        run_bench(scenario, duration=0.01)
