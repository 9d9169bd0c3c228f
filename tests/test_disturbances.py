"""Disturbances that change a physical parameter: FrictionChange, in files, in the diagram and
in a run."""

import json
import subprocess
import sys

import numpy as np
import pytest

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
        f"disturbances=[{{body: book}}, {item}]", "predictor.enabled=false"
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
        f"disturbances=[{SLIPPERY_HAND}]", "predictor.enabled=false", "duration=0.01"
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
        f"disturbances=[{SLIPPERY_HAND}]", "predictor.enabled=false", "duration=0.01"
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
    assert summary["dropped"] is True
    events = summary["events"]
    t_lift = events["Lift"]["on"][0]
    assert t_lift < 5.0
    t_close_off = events["Fingers-Close"]["off"][0]
    assert 5.0 < t_close_off < 5.6
    for name in ("Pre-Grasp", "Fingers-Open"):
        assert len(events[name]["on"]) == 2 and events[name]["on"][1] > t_close_off, name
    assert events["Lift"]["off"] and events["Lift"]["off"][0] > t_close_off
    assert summary["regrasp_count"] >= 2
    assert 0.0 < summary["reaction_time"] < 1.0
    signals = np.load(out / "signals.npz")
    t, p = signals["t"], signals["Fingers-Close.p"]
    assert p[(t > 5.0) & (t < t_close_off)].max() == pytest.approx(1.0)
