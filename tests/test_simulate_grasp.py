"""'drake-hds simulate': the Grasp Box hierarchy grasps the book under physics (paper Fig. 5).

Each scenario runs once per module, through the command line as a user runs it. The only
time-based input of the hierarchy is the root skill's activation step at 0.5 s; the order in
which primitives switch on and off is read from the logged activations.
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

FRONTAL = ["Pre-Grasp", "Grasp", "Fingers-Open", "Fingers-Close", "Lift"]
DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"


def _simulate(out, *overrides, scenario="undisturbed"):
    args = [sys.executable, "-m", "drake_hds.cli", "simulate", scenario, "--out", str(out),
            "--no-progress"]
    for override in overrides:
        args += ["--set", override]
    result = subprocess.run(args, capture_output=True, text=True, check=False, timeout=1500)
    summary = json.loads((out / "summary.json").read_text())
    signals = dict(np.load(out / "signals.npz"))
    return result, summary, signals


@pytest.fixture(scope="module")
def upright(tmp_path_factory):
    return _simulate(tmp_path_factory.mktemp("upright"))


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    return _simulate(tmp_path_factory.mktemp("flat"), "scene=book_flat", "duration=11")


def first_on(summary, name):
    on = summary["events"][name]["on"]
    assert on, f"{name} never came on"
    return on[0]


@pytest.mark.slow
def test_undisturbed_grasp_succeeds_by_contact_forces(upright):
    result, summary, signals = upright
    assert result.returncode == 0, result.stderr
    assert summary["success"] is True
    assert summary["skill"] == "Frontal"
    assert summary["final_object_height"] >= 0.10
    assert len(summary["fingers_in_contact"]) >= 2
    # The book stood on the table until Lift came on, and rose only after.
    t, height = signals["t"], signals["object.height"]
    t_lift = first_on(summary, "Lift")
    np.testing.assert_allclose(height[t < t_lift], 0.0, atol=2e-3)
    assert summary["lift_time"] is not None and summary["lift_time"] > t_lift
    # Held to the end: the last second stays above 10 cm.
    assert height[t > t[-1] - 1.0].min() >= 0.10


@pytest.mark.slow
def test_undisturbed_events_emerge_in_table_one_order(upright):
    _, summary, _ = upright
    events = summary["events"]
    assert events["Grasp-Box"]["on"] == [pytest.approx(0.5)]
    for name in FRONTAL + ["Frontal"]:
        assert len(events[name]["on"]) == 1, (name, events[name])
    on = {name: first_on(summary, name) for name in FRONTAL}
    # Pre-Grasp and Open first (together), then Grasp, then Close, then Lift.
    assert abs(on["Pre-Grasp"] - on["Fingers-Open"]) < 0.05
    assert max(on["Pre-Grasp"], on["Fingers-Open"]) < on["Grasp"] < on["Fingers-Close"]
    assert on["Fingers-Close"] < on["Lift"]
    # Pre-Grasp goes off after Grasp comes on; Grasp and Close overlap.
    assert events["Pre-Grasp"]["off"][0] > on["Grasp"]
    assert events["Grasp"]["off"][0] > on["Fingers-Close"] + 0.1
    # The competing skills stay off: the upright book makes Frontal responsible.
    assert events["Top"]["on"] == [] and events["Slide-and-Grasp"]["on"] == []


@pytest.mark.slow
def test_undisturbed_run_writes_every_result(upright, tmp_path_factory):
    result, summary, signals = upright
    out = next(p for p in tmp_path_factory.getbasetemp().glob("upright*"))
    for name in ("summary.json", "signals.npz", "replay.html", "diagram.dot", "Frontal.png",
                 "Grasp-Box.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "diagram.svg").exists() == (shutil.which("dot") is not None)
    assert "<html" in (out / "replay.html").read_text()[:2000].lower()
    assert signals["Frontal.stimulus_terms"].shape == (6, 5, len(signals["t"]))
    assert summary["real_time_factor"] > 0


@pytest.mark.slow
def test_flat_book_selects_a_flat_grasp_by_responsibility(flat):
    _, summary, _ = flat
    events = summary["events"]
    chosen = [s for s in ("Top", "Slide-and-Grasp") if events[s]["on"]]
    assert chosen == ["Slide-and-Grasp"]
    assert events["Frontal"]["on"] == []
    assert 0.5 < first_on(summary, "Slide-and-Grasp") < 1.0
    # Its sequence starts with the approach over the book.
    assert first_on(summary, "Slide-Approach") < first_on(summary, "Slide-Grasp")


@pytest.mark.slow
def test_flat_book_slide_and_grasp_completes_by_contact_forces(flat):
    result, summary, signals = flat
    assert result.returncode == 0, result.stderr
    assert summary["success"] is True
    assert summary["skill"] == "Slide-and-Grasp"
    assert summary["final_object_height"] >= 0.10
    assert len(summary["fingers_in_contact"]) >= 2
    # The chain of Slide-and-Grasp, each primitive after its predecessor, each on once.
    order = ["Slide-Approach", "Slide-Grasp", "Fingers-Close", "Slide-Push", "Slide-Lift"]
    on = [first_on(summary, name) for name in order]
    assert on == sorted(on), dict(zip(order, on, strict=True))
    for name in order:
        assert len(summary["events"][name]["on"]) == 1, (name, summary["events"][name])
    # The book stayed on the table until the lift came on: it slid towards the robot (-x)
    # while held, by contact only (no weld: its height stays 0 while it slides).
    t, height, pose = signals["t"], signals["object.height"], signals["object.pose"]
    t_push, t_lift = first_on(summary, "Slide-Push"), first_on(summary, "Slide-Lift")
    np.testing.assert_allclose(height[t < t_lift], 0.0, atol=5e-3)
    x_before = pose[4, t < t_push][-1]
    x_at_lift = pose[4, t < t_lift][-1]
    np.testing.assert_allclose(x_before, 0.8, atol=5e-3)
    # Slide-Push moves the hand 8 cm (latched goal); the book follows by friction over at
    # least half of it (the point-contact pads let the hand slip about 3 cm over the
    # book's edge, models/README.md).
    assert x_before - x_at_lift > 0.04, (x_before, x_at_lift)
    assert summary["lift_time"] is not None and summary["lift_time"] > t_lift
    # Held to the end: the last second stays above 10 cm.
    assert height[t > t[-1] - 1.0].min() >= 0.10


@pytest.fixture(scope="module")
def tipped(tmp_path_factory):
    """diagrams/scenarios/falling_book.yaml: the book stands at (0.74, -0.28); tipped towards
    +y, it lands flat about 16 cm from there."""
    return _simulate(tmp_path_factory.mktemp("tipped"), scenario="falling_book")


@pytest.mark.slow
def test_a_tipped_book_is_lifted_by_the_skill_grasp_box_switches_to(tipped):
    """Frontal reaches; the book falls over; the prediction error and the lost responsibility
    inhibit Frontal, and the skill Grasp Box switches to grasps the book where it now lies
    (its goals follow the book) and lifts it."""
    result, summary, signals = tipped
    assert result.returncode == 0, result.stderr
    events = summary["events"]
    assert events["Frontal"]["on"] and events["Frontal"]["off"], events["Frontal"]
    assert summary["skill"] in ("Slide-and-Grasp", "Top"), summary["skill"]
    assert first_on(summary, summary["skill"]) > events["Frontal"]["off"][0] - 0.2
    assert summary["success"] is True
    assert summary["left_table"] is None and summary["dropped"] is False
    assert summary["disturbance_time"] == pytest.approx(1.2)
    # The switch: Slide-and-Grasp (or Top) came on within half a second of the push.
    assert 0.0 < summary["reaction_time"] <= 0.6, summary["reaction_time"]
    # The book lay flat, away from where it stood, before it was lifted.
    t, pose = signals["t"], signals["object.pose"]
    before_lift = t < summary["lift_time"]
    w, x, y, z = pose[:4, before_lift][:, -1]
    up_z = w * w - x * x - y * y + z * z
    assert abs(up_z) < 0.3
    assert np.linalg.norm(pose[4:6, before_lift][:, -1] - [0.74, -0.28]) > 0.1


@pytest.mark.slow
def test_a_book_tipped_the_other_way_is_lifted_too(tmp_path):
    """The same push towards -y: the book lands at y = -0.435, farther out on the arm's side,
    and the switch to Slide-and-Grasp still lifts it there."""
    result, summary, signals = _simulate(
        tmp_path, "disturbances.0.force=[0, -2.5, 0]", scenario="falling_book")
    assert result.returncode == 0, result.stderr
    assert summary["success"] is True
    assert summary["skill"] == "Slide-and-Grasp"
    assert first_on(summary, "Slide-and-Grasp") > summary["disturbance_time"]
    assert 0.0 < summary["reaction_time"] <= 0.6, summary["reaction_time"]
    t, pose = signals["t"], signals["object.pose"]
    landed = pose[4:6, t < summary["lift_time"]][:, -1]
    assert landed[1] < -0.38, landed  # it fell towards -y, not +y


#: Pre-Grasp's reach 20 cm shorter (margin 0.2 m): the book, 0.92 m from the shoulder, is
#: beyond it, so Frontal is not responsible, as if the book were out of its reach.
FRONTAL_OUT_OF_ITS_WORKSPACE = (
    "spec.primitives.Pre-Grasp.parts.0.primitive.responsibility.margin=0.2")


@pytest.mark.slow
def test_top_grasps_and_lifts_the_upright_book_when_frontal_is_not_responsible(tmp_path):
    result, summary, signals = _simulate(tmp_path / "out", FRONTAL_OUT_OF_ITS_WORKSPACE,
                                         "duration=8")
    assert result.returncode == 0, result.stderr
    events = summary["events"]
    assert events["Frontal"]["on"] == []
    assert summary["skill"] == "Top"
    assert summary["success"] is True
    order = ["Top-Pre-Grasp", "Top-Grasp", "Fingers-Close", "Top-Lift"]
    on = [first_on(summary, name) for name in order]
    assert on == sorted(on), dict(zip(order, on, strict=True))
    # It was lifted standing: Top took it by its top edge.
    w, x, y, z = signals["object.pose"][:4, -1]
    assert w * w - x * x - y * y + z * z > 0.7


@pytest.mark.slow
def test_undisturbed_grasp_is_the_same_with_the_predictor(upright, tmp_path):
    """The predictor is on by default (``upright``); with nothing in the way its cost stays
    low and the run is the one without it."""
    _, on, _ = upright
    _, off, _ = _simulate(tmp_path, "predictor.enabled=false")
    assert on["success"] and off["success"]
    assert on["skill"] == off["skill"] == "Frontal"
    assert on["max_predicted_cost"] < 0.1
    assert "max_predicted_cost" not in off
    assert on["lift_time"] == pytest.approx(off["lift_time"], abs=0.02)
    assert on["events"].keys() == off["events"].keys()
    for name, events in on["events"].items():
        for kind in ("on", "off"):
            np.testing.assert_allclose(events[kind], off["events"][name][kind], atol=0.01,
                                       err_msg=f"{name} {kind}")


#: The summary keys that a run stopped by ``stop_when`` shares with the full run.
OUTCOME_KEYS = ("success", "skill", "lift_time", "left_table", "dropped", "outcome",
                "disturbance_time",
                "disturbance_windows", "reaction_time", "regrasp_count")


@pytest.mark.slow
@pytest.mark.parametrize("fixture", ["upright", "tipped"])
def test_a_run_stopped_once_decided_has_the_full_runs_outcome(fixture, request, tmp_path):
    """`stop_when: {lifted_for: 1.0}` ends the run once the book has been held 1 s; its
    outcome keys and events are those of the full run, which goes on to the duration."""
    _, full, _ = request.getfixturevalue(fixture)
    scenario = "undisturbed" if fixture == "upright" else "falling_book"
    result, stopped, signals = _simulate(tmp_path, "stop_when={lifted_for: 1.0}",
                                         scenario=scenario)
    assert result.returncode == 0, result.stderr
    assert full["stopped"] is None
    assert stopped["stopped"]["reason"] == "held for 1 s"
    assert stopped["sim_time"] == stopped["stopped"]["time"] < full["sim_time"] - 0.5
    assert signals["t"][-1] <= stopped["sim_time"]
    for key in OUTCOME_KEYS:
        assert stopped[key] == full[key], key
    assert stopped["events"] == full["events"]
