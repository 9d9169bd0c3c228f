"""Adaptation under disturbances (paper Section IV-A/B) through ``drake-hds simulate``: the
moved book (local adaptation), the falling book's negative control (between skills)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from spec_edits import WITHOUT_CLOSE_PREDICTION_ERROR, WITHOUT_PREDICTION_ERROR


def _simulate(out: Path, scenario: str, *overrides: str):
    args = [sys.executable, "-m", "drake_hds.cli", "simulate", scenario, "--out", str(out),
            "--no-progress"]
    for override in overrides:
        args += ["--set", override]
    result = subprocess.run(args, capture_output=True, text=True, check=False, timeout=1500)
    assert (out / "summary.json").is_file(), result.stderr
    return result, json.loads((out / "summary.json").read_text()), dict(
        np.load(out / "signals.npz"))


@pytest.mark.slow
def test_moved_book_is_grasped_by_frontal_where_it_now_stands(tmp_path):
    """A push slides the upright book about 9 cm away from the robot during the reach; the
    primitives relative to the book follow it, and Frontal grasps and lifts it there
    without a switch or a re-grasp."""
    result, summary, signals = _simulate(tmp_path, "moved_book")
    assert result.returncode == 0, result.stderr
    assert summary["success"] is True
    assert summary["skill"] == "Frontal"
    assert summary["disturbance_time"] == pytest.approx(1.2)
    events = summary["events"]
    assert events["Frontal"]["off"] == [] and len(events["Frontal"]["on"]) == 1
    for other in ("Top", "Slide-and-Grasp"):
        assert events[other]["on"] == [], other
    assert summary["regrasp_count"] == 0
    # Nothing reacted: every activation stays within 0.25 of the run without the push (up to
    # a 50 ms shift of a switch), so there is no reaction time.
    assert summary["reaction_time"] is None
    # The book slid 5-10 cm along x, stayed upright, and was grasped where it stopped.
    t, pose = signals["t"], signals["object.pose"]
    t_grasp = events["Fingers-Close"]["on"][0]
    k0, k = 0, int(np.flatnonzero(t >= t_grasp)[0])
    moved = pose[4:, k] - pose[4:, k0]
    assert 0.05 <= moved[0] <= 0.10 and abs(moved[1]) < 0.01, moved
    # It had come to rest before the fingers closed on it.
    k_before = int(np.flatnonzero(t >= t_grasp - 0.1)[0])
    assert np.linalg.norm(pose[4:, k] - pose[4:, k_before]) < 1e-3
    assert (tmp_path / "activations.png").is_file()


@pytest.mark.slow
def test_without_prediction_error_the_falling_book_is_not_recovered(tmp_path):
    """The negative control of the falling book (tests/test_simulate_grasp.py): with w_p = 0
    in every activation dynamics and Grasp Box's w_r at the paper's 1.5, nothing switches.
    Frontal stays on over the fallen book and nothing lifts it. (With w_p = 0 in the
    sequence skills alone the book is still recovered: the switch between skills is made by
    Grasp Box, whose own w_p reads Frontal's prediction error. The responsibility, which also
    drops for a flat book, is not enough on its own with w_r = 1.5; with the shipped w_r = 4
    it is a second way to the switch: Frontal went off at 1.60 s with w_p = 0.)

    The predictor is off here, because it is a second way to the switch: with it on, the
    look-ahead sees Frontal, which goes on following the fallen book, drive J6 into its
    lower limit (C = 1 from 1.45 s), Grasp Box inhibits Frontal, and Slide-and-Grasp lifts
    the book (at 6.58 s, measured at b06e3cc). In the shipped run the prediction error
    switches first, and C stays below 0.2."""
    result, summary, _ = _simulate(
        tmp_path / "out", "falling_book",
        *WITHOUT_PREDICTION_ERROR, "spec.skills.Grasp-Box.w_r=1.5", "duration=6",
        "predictor.enabled=false",
    )
    assert result.returncode == 1, result.stderr  # ran to the end, without success
    assert summary["success"] is False
    events = summary["events"]
    assert events["Frontal"]["off"] == []
    for other in ("Top", "Slide-and-Grasp"):
        assert events[other]["on"] == [], other
    assert summary["lift_time"] is None


def _after(times, t0):
    return [t for t in times if t > t0]


@pytest.mark.slow
def test_slipped_book_is_regrasped_after_the_sequence_re_enters(tmp_path):
    """The finger pads lose their grip just after Lift came on: the book slides out of the
    closed hand back onto the table and the hand rises off it. Fingers-Close's prediction
    error becomes large, the sequence re-enters (Pre-Grasp, Fingers-Open, then Grasp and
    Fingers-Close again after the first Lift on), and the re-grasp lifts the book."""
    result, summary, signals = _simulate(tmp_path, "slip")
    assert result.returncode == 0, result.stderr
    assert summary["success"] is True
    assert summary["skill"] == "Frontal"
    # One re-grasp: Fingers-Close closes on the book a second time.
    assert summary["regrasp_count"] == 1
    assert len(summary["events"]["Fingers-Close"]["on"]) == 2
    events = summary["events"]
    t_lift = events["Lift"]["on"][0]
    assert _after(events["Grasp"]["on"], t_lift) or _after(events["Fingers-Close"]["on"], t_lift)
    # Fingers-Close went off (inhibited by its own prediction error) after the slip began
    # and before the re-entry.
    t_slip = summary["disturbance_time"]
    t_close_off = events["Fingers-Close"]["off"][0]
    assert t_slip < t_close_off < _after(events["Pre-Grasp"]["on"], t_lift)[0]
    # The lost load gives the slip away while the fingers still hold the book's sides (0.19
    # s after it); without Close's held-load term only the fingers closing past the book's
    # top, 0.8 s after it, did.
    assert t_close_off - t_slip < 0.4
    t, p_close = signals["t"], signals["Fingers-Close.p"]
    window = (t > t_slip) & (t <= t_close_off)
    assert p_close[window].max() > 0.9
    assert summary["reaction_time"] is not None
    # The book was lifted again after the re-grasp; no skill switch.
    assert summary["lift_time"] > events["Fingers-Close"]["on"][-1]
    for other in ("Top", "Slide-and-Grasp"):
        assert events[other]["on"] == [], other
    assert (tmp_path / "Frontal.reentry.png").is_file()


@pytest.mark.slow
def test_without_close_prediction_error_the_slipped_book_is_not_regrasped(tmp_path):
    """The negative control of the slip: with Fingers-Close's prediction error disabled,
    nothing tells the sequence that the book is gone; it does not re-enter, and the book
    stays on the table."""
    result, summary, signals = _simulate(
        tmp_path / "out", "slip",
        *WITHOUT_CLOSE_PREDICTION_ERROR,
    )
    assert result.returncode == 1, result.stderr  # ran to the end, without success
    assert summary["success"] is False
    assert summary["regrasp_count"] == 0
    assert signals["Fingers-Close.p"].max() < 1e-3
    events = summary["events"]
    t_lift = events["Lift"]["on"][0]
    assert not _after(events["Grasp"]["on"], t_lift)
    assert not _after(events["Fingers-Close"]["on"], t_lift)
