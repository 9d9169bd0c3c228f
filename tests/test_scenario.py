"""Scenarios and 'drake-hds simulate / render / bench': loading, overrides, bad input."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_hds.errors import InputError
from drake_hds.scenario import (
    DIAGRAMS_DIR,
    Scenario,
    build_scenario_diagram,
    initialize_context,
    load_scenario,
)

GRASP_BOX = DIAGRAMS_DIR / "grasp_box.yaml"


def _drake_hds(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", *map(str, args)],
        capture_output=True, text=True, check=False, cwd=cwd, timeout=600,
    )


def test_shipped_scenario_loads_with_overrides():
    scenario = load_scenario("undisturbed", ["scene=book_flat", "plant_config.time_step=5e-4"])
    assert scenario.name == "undisturbed"
    assert scenario.scene == "book_flat"
    assert scenario.plant_config.time_step == 5e-4
    # Fields the override did not touch keep the file's values and the defaults.
    assert scenario.activation_time == 0.5
    assert scenario.plant_config.discrete_contact_approximation == "sap"
    assert load_scenario("undisturbed").scene == "book_upright"


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["durationx=3"], r"--set durationx=3: durationx: unknown key"),
        (["duration=abc"], r"--set duration=abc: duration: expected a number, got 'abc'"),
        (["duration=-1"],
         r"undisturbed.yaml with the --set overrides: duration: expected a finite number > 0"),
        (["q_arm_start=[0, 1]"], r"q_arm_start: expected null or a list of 7 finite numbers"),
        (["disturbances=[{body: book, force: [1, 2]}]"],
         r"disturbances\[0\]\.force: expected 3 finite numbers"),
        (["controller.task_gain=0"], r"controller\.task_gain: expected a finite number > 0"),
    ],
)
def test_bad_override_is_one_input_error(overrides, message):
    with pytest.raises(InputError, match=message):
        load_scenario("undisturbed", overrides)


def test_unknown_scenario_lists_the_shipped_ones():
    with pytest.raises(InputError, match=r"scenario 'nope': expected one of \[.*'undisturbed'"):
        load_scenario("nope")


def test_start_state_follows_the_scenario():
    scenario = Scenario(
        name="t", q_arm_start=[0.1, -0.2, 0.3, 1.2, -0.1, 0.2, 0.0],
        book_position=[0.8, -0.35, 0.87], book_rpy_deg=[0.0, 0.0, 30.0],
    )
    built = build_scenario_diagram(scenario, log_signals=False)
    context = built.diagram.CreateDefaultContext()
    initialize_context(scenario, built.scene, context)
    plant = built.scene.plant
    plant_context = plant.GetMyContextFromRoot(context)
    q_arm = [j.get_angle(plant_context) for j in built.scene.arm_joints]
    np.testing.assert_allclose(q_arm, scenario.q_arm_start, atol=0)
    X_WB = plant.GetFreeBodyPose(plant_context, built.scene.book_body)
    np.testing.assert_allclose(X_WB.translation(), [0.8, -0.35, 0.87], atol=1e-12)
    np.testing.assert_allclose(
        X_WB.rotation().matrix()[:2, 0], [np.cos(np.pi / 6), np.sin(np.pi / 6)], atol=1e-12
    )


def _bad_spec(tmp_path: Path, old: str, new: str) -> Path:
    text = GRASP_BOX.read_text()
    assert old in text, old
    spec = tmp_path / "bad_spec.yaml"
    spec.write_text(text.replace(old, new, 1))
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(f"skill_spec: {spec}\nduration: 0.1\n")
    return scenario


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("children: [Pre-Grasp, Grasp,", "children: [Pre-Grasp, Grsp,",
         r"bad_spec.yaml: .*Grsp"),
        ("W_i: [[3.6, -4.0, -4.0],\n          [-4.0, 3.6, -4.0],\n",
         "W_i: [[3.6, -4.0, -4.0],\n", r"bad_spec.yaml: .*W_i"),
        ("w_r: 1.5", "w_r: .nan", r"bad_spec.yaml: .*w_r: expected a number, got NaN"),
    ],
    ids=["unknown-mp", "w_i-shape", "nan-weight"],
)
def test_bad_spec_fails_with_one_line_and_exit_2(tmp_path, old, new, message):
    scenario = _bad_spec(tmp_path, old, new)
    result = _drake_hds("simulate", scenario, "--out", tmp_path / "out", "--no-progress")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert re.search(message, lines[0]), lines[0]
    assert not (tmp_path / "out").exists(), "nothing is written on bad input"


def test_bad_scenario_file_names_file_and_key(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("duration: 1\nbook_positon: [0.8, -0.4, 0.87]\n")
    result = _drake_hds("simulate", path, "--out", tmp_path / "out")
    assert result.returncode == 2
    assert result.stderr.strip() == (
        f"drake-hds: error: {path}: book_positon: unknown key (expected one of "
        "['activation_time', 'book_position', 'book_position_noise', 'book_rpy_deg', "
        "'controller', 'disturbances', 'duration', 'log_period', 'name', 'plant_config', "
        "'q_arm_start', 'q_hand_start', 'random_seed', 'scene', 'simulator_config', "
        "'skill_spec'])"
    )


def test_render_writes_the_diagram_graph_named_after_the_spec(tmp_path):
    result = _drake_hds("render", GRASP_BOX, "--out", tmp_path / "g.dot", "--max-depth", "1")
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "g.dot").read_text()
    for name in ("Grasp-Box", "Frontal", "Top", "Slide-and-Grasp", "Pre-Grasp", "Lift"):
        assert name in text, name
    assert (tmp_path / "g.svg").exists() == ("hint: install Graphviz" not in result.stderr)


def test_simulate_writes_every_result(tmp_path):
    out = tmp_path / "out"
    result = _drake_hds(
        "simulate", "undisturbed", "--set", "duration=0.3", "--out", out, "--no-progress",
    )
    # 0.3 s is too short to grasp: the run completes without success.
    assert result.returncode == 1, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= {"scenario", "success", "skill", "events", "lift_time",
                            "final_object_height", "sim_time", "wall_time", "real_time_factor"}
    assert summary["success"] is False and summary["lift_time"] is None
    assert summary["sim_time"] == pytest.approx(0.3)
    assert summary["events"]["Grasp-Box"] == {"on": [], "off": []}
    signals = np.load(out / "signals.npz")
    assert signals["t"][-1] == pytest.approx(0.3)
    for key in ("Frontal.potential", "Frontal.stimulus_terms", "Pre-Grasp.g", "book.pose",
                "book.height", "Grasp-Box.activation"):
        assert key in signals, key
    assert signals["Frontal.stimulus_terms"].shape[:2] == (6, 5)
    for name in ("replay.html", "diagram.dot", "Frontal.png", "Grasp-Box.png"):
        assert (out / name).stat().st_size > 0, name


def test_diverging_run_stops_with_its_time_and_keeps_what_was_logged(tmp_path):
    out = tmp_path / "out"
    push = "disturbances=[{body: book, start: 0.05, duration: 0.05, force: [0, 0, 1e300]}]"
    result = _drake_hds(
        "simulate", "undisturbed", "--set", "duration=0.3", "--set", push, "--out", out,
        "--no-progress",
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("drake-hds: error: t = 0.05"), lines
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is False
    assert summary["error"].startswith("t = 0.05")
    assert summary["sim_time"] == pytest.approx(0.05, abs=2e-3)
    signals = np.load(out / "signals.npz")
    assert 0.04 < signals["t"][-1] <= 0.051
