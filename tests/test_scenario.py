"""Scenarios and 'drake-hds simulate / render / bench': loading, overrides, bad input."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder

from drake_hds.errors import InputError
from drake_hds.outputs.diagram_graph import GRAPHVIZ_HINT
from drake_hds.robot import POSTURES
from drake_hds.scenario import (
    CONTACT_MODELS,
    CONTACT_SURFACE_REPRESENTATIONS,
    DIAGRAMS_DIR,
    SCENARIOS_DIR,
    ObjectStart,
    Scenario,
    build_scenario_diagram,
    initialize_context,
    load_scenario,
    run_scenario,
)

GRASP_BOX = DIAGRAMS_DIR / "grasp_box.yaml"
UNDISTURBED = SCENARIOS_DIR / "undisturbed.yaml"


def _drake_hds(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", *map(str, args)],
        capture_output=True, text=True, check=False, cwd=cwd, timeout=600,
    )


def _error_lines(stderr: str) -> list[str]:
    """The stderr lines besides the Graphviz hint (printed where ``dot`` is not installed)."""
    lines = stderr.strip().splitlines()
    assert lines.count(GRAPHVIZ_HINT) <= 1, stderr
    return [line for line in lines if line != GRAPHVIZ_HINT]


def test_shipped_scenario_loads_with_overrides():
    scenario = load_scenario("undisturbed", ["scene=book_flat", "plant_config.time_step=5e-4"])
    assert scenario.name == "undisturbed"
    assert scenario.scene == "book_flat"
    assert scenario.plant_config.time_step == 5e-4
    # Fields the override did not touch keep the file's values and the defaults.
    assert scenario.activation_time == 0.5
    assert scenario.plant_config.discrete_contact_approximation == "sap"
    assert load_scenario("undisturbed").scene == "book_upright"


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS_DIR.glob("*.yaml")))
def test_every_shipped_scenario_loads_and_builds(name):
    scenario = load_scenario(name)
    assert scenario.name == name
    build_scenario_diagram(scenario, log_signals=False)


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["durationx=3"], r"--set durationx=3: durationx: unknown key"),
        (["duration=abc"], r"--set duration=abc: duration: expected a number, got 'abc'"),
        (["duration=-1"],
         r"undisturbed.yaml with the --set overrides: duration: expected a finite number > 0"),
        (["q_arm_start=[0, 1]"], r"q_arm_start: expected null or a list of 7 finite numbers"),
        (["start_posture=home"], r"start_posture: expected one of \['ready'\], got 'home'"),
        (["disturbances=[{body: book, force: [1, 2]}]"],
         r"disturbances\[0\]\.force: expected 3 finite numbers"),
        (["controller.task_gain=0"], r"controller\.task_gain: expected a finite number > 0"),
        (["plant_config.contact_surface_representation=quad"],
         r"plant_config\.contact_surface_representation: expected one of \['triangle', "
         r"'polygon'\], got 'quad'"),
        # Drake aborts the process on these two instead of raising.
        (["plant_config.stiction_tolerance=0"],
         r"plant_config\.stiction_tolerance: expected a finite number > 0, got 0\.0"),
        (["plant_config.sap_near_rigid_threshold=-1"],
         r"plant_config\.sap_near_rigid_threshold: expected a finite number >= 0"),
        (["plant_config.penetration_allowance=0"],
         r"plant_config\.penetration_allowance: expected a finite number > 0"),
        # A zero step never ends the run; a start after the end aborts it.
        (["simulator_config.max_step_size=0"],
         r"simulator_config\.max_step_size: expected a finite step > 0 s, got 0\.0"),
        (["duration=1", "simulator_config.start_time=1"],
         r"simulator_config\.start_time: expected a finite time < duration \(1 s\), got 1\.0"),
        (["simulator_config.target_realtime_rate=-1"],
         r"simulator_config\.target_realtime_rate: expected a finite number >= 0"),
        (["hierarchy=lean"], r"hierarchy: removed: the hierarchy has one build now"),
        (["hierarchy_time_step=-0.001"], r"hierarchy_time_step: expected null \(the plant's "
         r"step\) or a step >= 0 s"),
        (["controller_period=-0.002"], r"controller_period: expected a finite period >= 0 s"),
        (["log_period=0.0045"], r"log_period: expected a whole number of plant steps "
         r"\(plant_config\.time_step = 0\.001 s\), got 0\.0045"),
    ],
)
def test_bad_override_is_one_input_error(overrides, message):
    with pytest.raises(InputError, match=message):
        load_scenario("undisturbed", overrides)


def test_listed_contact_settings_are_the_ones_drake_accepts():
    """Each listed value builds a plant (a scenario that passes validation builds), and near
    misses make Drake throw as they make validation fail."""

    def builds(**kwargs) -> bool:
        config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap",
                                      **kwargs)
        try:
            AddMultibodyPlant(config, DiagramBuilder())
        except RuntimeError:
            return False
        return True

    for value in CONTACT_MODELS:
        assert builds(contact_model=value), value
        load_scenario("undisturbed", [f"plant_config.contact_model={value}"])
    for value in CONTACT_SURFACE_REPRESENTATIONS:
        assert builds(contact_surface_representation=value), value
    assert not builds(contact_model="hydroelastic_fallback")
    assert not builds(contact_surface_representation="quad")


def test_run_scenario_writes_nothing_on_bad_input(tmp_path):
    scenario = Scenario(name="bad", scene="book_upright", duration=0.1, activation_time=math.inf,
                        simulator_config=SimulatorConfig(integration_scheme="euler"))
    with pytest.raises(InputError, match=r"simulator_config\.integration_scheme: expected one of"):
        run_scenario(scenario, out_dir=tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "override, key, expected",
    [
        ("plant_config.time_step=0", "plant_config.time_step",
         ["expected a finite time step > 0 s", "got 0.0"]),
        ("plant_config.discrete_contact_approximation=tamsi",
         "plant_config.discrete_contact_approximation", ["expected 'sap'", "got 'tamsi'"]),
        ("plant_config.contact_model=foo", "plant_config.contact_model",
         [f"expected one of {list(CONTACT_MODELS)}", "got 'foo'"]),
        ("simulator_config.integration_scheme=foo", "simulator_config.integration_scheme",
         [f"expected one of {GetIntegrationSchemes()}", "got 'foo'"]),
    ],
    ids=["time-step", "tamsi", "contact-model", "integration-scheme"],
)
def test_bad_plant_or_simulator_config_is_one_line_and_exit_2(tmp_path, override, key, expected):
    out = tmp_path / "out"
    result = _drake_hds("simulate", "undisturbed", "--set", override, "--out", out,
                        "--no-progress")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(
        f"drake-hds: error: {UNDISTURBED} with the --set overrides: {key}: "
    ), lines[0]
    for text in expected:
        assert text in lines[0], (text, lines[0])
    assert not out.exists() or not any(out.iterdir()), "nothing is written on bad input"


def test_unknown_scenario_lists_the_shipped_ones():
    with pytest.raises(InputError, match=r"scenario 'nope': expected one of \[.*'undisturbed'"):
        load_scenario("nope")


def test_start_state_follows_the_scenario():
    scenario = Scenario(
        name="t", scene="book_upright", q_arm_start=[0.1, -0.2, 0.3, 1.2, -0.1, 0.2, 0.0],
        objects={"book": ObjectStart(position=[0.8, -0.35, 0.87], rpy_deg=[0.0, 0.0, 30.0])},
    )
    built = build_scenario_diagram(scenario, log_signals=False)
    context = built.diagram.CreateDefaultContext()
    initialize_context(scenario, built.scene, context)
    plant = built.scene.plant
    plant_context = plant.GetMyContextFromRoot(context)
    q_arm = [j.get_angle(plant_context) for j in built.scene.arm_joints]
    np.testing.assert_allclose(q_arm, scenario.q_arm_start, atol=0)
    X_WB = plant.GetFreeBodyPose(plant_context, built.scene.objects["book"])
    np.testing.assert_allclose(X_WB.translation(), [0.8, -0.35, 0.87], atol=1e-12)
    np.testing.assert_allclose(
        X_WB.rotation().matrix()[:2, 0], [np.cos(np.pi / 6), np.sin(np.pi / 6)], atol=1e-12
    )


def test_every_scenario_starts_in_the_ready_posture_by_default():
    """The start does not depend on the book: the same joint angles for both scenes."""
    for scene in ("book_upright", "book_flat"):
        scenario = Scenario(name="t", scene=scene)
        built = build_scenario_diagram(scenario, log_signals=False)
        context = built.diagram.CreateDefaultContext()
        initialize_context(scenario, built.scene, context)
        plant_context = built.scene.plant.GetMyContextFromRoot(context)
        q_arm = [j.get_angle(plant_context) for j in built.scene.arm_joints]
        np.testing.assert_allclose(q_arm, POSTURES["ready"], atol=0)


def _bad_spec(tmp_path: Path, old: str, new: str) -> Path:
    text = GRASP_BOX.read_text()
    assert old in text, old
    spec = tmp_path / "bad_spec.yaml"
    spec.write_text(text.replace(old, new, 1))
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(f"skill_spec: {spec}\nscene: book_upright\nduration: 0.1\n"
                        "activation_time: .inf\n")
    return scenario


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("children: [Pre-Grasp, Grasp,", "children: [Pre-Grasp, Grsp,",
         r"bad_spec.yaml: .*Grsp"),
        ("W_i: [[3.6, -4.0, -4.0],\n          [-4.0, 3.6, -4.0],\n",
         "W_i: [[3.6, -4.0, -4.0],\n", r"bad_spec.yaml: .*W_i"),
        ("w_r: 4.0", "w_r: .nan", r"bad_spec.yaml: .*w_r: expected a number, got NaN"),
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
        "['activation_time', 'behaviour_tree', 'controller', 'controller_period', "
        "'coordinator', 'disturbances', 'duration', 'hierarchy_time_step', "
        "'log_period', 'name', 'objects', 'plant_config', 'predictor', 'q_arm_start', "
        "'q_hand_start', 'random_seed', 'scene', 'simulator_config', 'skill_spec', "
        "'spec_fragments', 'spec_overrides', 'start_posture', 'stop_when'])"
    )


def test_render_writes_the_diagram_graph_named_after_the_spec(tmp_path):
    # The hierarchy is one sub-Diagram: its MPs and ADs are one level down.
    result = _drake_hds("render", GRASP_BOX, "--out", tmp_path / "g.dot", "--max-depth", "2")
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "g.dot").read_text()
    for name in ("skill_hierarchy", "Grasp-Box", "Frontal", "Top", "Slide-and-Grasp",
                 "Pre-Grasp", "Lift", "task_space_controller", "task_kinematics"):
        assert name in text, name
    result = _drake_hds("render", GRASP_BOX, "--out", tmp_path / "p.dot", "--max-depth", "1")
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "p.dot").read_text()
    assert "skill_hierarchy" in text and "Pre-Grasp" not in text
    assert (tmp_path / "g.svg").exists() == ("hint: install Graphviz" not in result.stderr)


def test_simulate_writes_every_result(tmp_path):
    out = tmp_path / "out"
    result = _drake_hds(
        "simulate", "undisturbed", "--set", "duration=0.3", "--set", "activation_time=.inf",
        "--out", out, "--no-progress",
    )
    # 0.3 s is too short to grasp: the run completes without success.
    assert result.returncode == 1, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= {"scenario", "success", "skill", "events", "lift_time",
                            "final_object_height", "sim_time", "wall_time", "real_time_factor"}
    assert summary["success"] is False and summary["lift_time"] is None
    # Nothing was activated, and 0.3 s is shorter than a stall: the run was cut short.
    assert summary["outcome"] == "not_finished" and summary["object"] == "book"
    assert summary["sim_time"] == pytest.approx(0.3)
    assert summary["events"]["Grasp-Box"] == {"on": [], "off": []}
    signals = np.load(out / "signals.npz")
    assert signals["t"][-1] == pytest.approx(0.3)
    for key in ("Frontal.potential", "Frontal.stimulus_terms", "Pre-Grasp.g", "object.pose",
                "object.height", "Grasp-Box.activation"):
        assert key in signals, key
    assert signals["Frontal.stimulus_terms"].shape[:2] == (6, 5)
    for name in ("replay.html", "diagram.dot", "Frontal.png", "Grasp-Box.png"):
        assert (out / name).stat().st_size > 0, name


def test_diverging_run_stops_with_its_time_and_keeps_what_was_logged(tmp_path):
    out = tmp_path / "out"
    push = "disturbances=[{body: book, start: 0.05, duration: 0.05, force: [0, 0, 1e300]}]"
    result = _drake_hds(
        "simulate", "undisturbed", "--set", "duration=0.3", "--set", "activation_time=.inf",
        "--set", push, "--out", out,
        "--no-progress",
    )
    assert result.returncode == 3
    lines = _error_lines(result.stderr)
    assert len(lines) == 1 and lines[0].startswith("drake-hds: diverged: t = 0.05"), lines
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is False
    assert summary["error"].startswith("t = 0.05")
    assert summary["sim_time"] == pytest.approx(0.05, abs=2e-3)
    signals = np.load(out / "signals.npz")
    assert 0.04 < signals["t"][-1] <= 0.051


@pytest.mark.slow
def test_book_pushed_off_the_table_comes_to_rest_on_the_floor(tmp_path):
    """A 2 N s sideways push (20 N for 0.1 s) at the upright book's centre towards the
    table's near (-y) edge throws it off; it lands on the floor (world z = 0), 0.75 m below
    the table top, and lies still there. The skills stay off (the root is never activated).
    How it tumbles and bounces is chaotic (a change at the level of rounding moves the landing by
    centimetres), so the run is long enough for any landing to have come to rest."""
    out = tmp_path / "out"
    push = "disturbances=[{body: book, start: 0.0, duration: 0.1, force: [0, -20, 0]}]"
    result = _drake_hds(
        "simulate", "undisturbed", "--set", "duration=1.5", "--set", "activation_time=.inf",
        "--set", push, "--out", out, "--no-progress",
    )
    assert result.returncode == 1, result.stderr
    assert _error_lines(result.stderr) == [], result.stderr
    summary = json.loads((out / "summary.json").read_text())
    left = summary["left_table"]
    assert isinstance(left, float) and 0.1 < left < 0.6, left
    assert f"book off the table at {left:.2f} s" in result.stdout, result.stdout
    table_top = 0.75
    # The book's lowest point rests on the floor (hydroelastic: a fraction of a millimetre in).
    assert abs(summary["final_object_height"] + table_top) < 2e-3
    signals = np.load(out / "signals.npz")
    t, p_WB = signals["t"], signals["object.pose"][4:]
    assert 0.0 < p_WB[2, -1] < 0.15, "its centre at most half its height above the floor"
    still = t >= t[-1] - 0.1
    np.testing.assert_allclose(p_WB[:, still], p_WB[:, -1:].repeat(still.sum(), 1), atol=1e-3)
    # It left the table when its lowest point first dropped 5 cm below the top.
    height = signals["object.height"]
    k = int(np.argmax(height < -0.05))
    assert t[k] == pytest.approx(left, abs=1e-9) and np.all(height[:k] >= -0.05)


def test_meshcat_does_not_change_the_run():
    """The recording visualizer publishes at plant steps, so a run with Meshcat (drake-hds
    simulate) takes the same steps as the same run without it (a sweep's trial): the same
    state after the same steps."""
    from pydrake.geometry import Meshcat

    from drake_hds.scenario import make_simulator

    scenario = load_scenario("undisturbed", ["predictor.enabled=false", "duration=0.1",
                                             "activation_time=.inf"])
    runs = []
    for meshcat in (None, Meshcat()):
        built = build_scenario_diagram(scenario, meshcat=meshcat, log_signals=False)
        simulator = make_simulator(built)
        context = simulator.get_mutable_context()
        initialize_context(scenario, built.scene, context)
        simulator.Initialize()
        simulator.AdvanceTo(0.1)
        plant = built.scene.plant
        runs.append((simulator.get_num_steps_taken(), np.concatenate([
            plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context)),
            built.hierarchy.GetStateVector(context)])))
    (steps, x), (steps_meshcat, x_meshcat) = runs
    assert steps_meshcat == steps == 100
    np.testing.assert_array_equal(x_meshcat, x)


def test_a_book_that_starts_inside_another_body_is_one_input_error(tmp_path):
    """A start pose of the book 5 mm into the obstacle (contact would throw it off the table at
    the first step): one line naming the key and the body, exit 2, nothing written."""
    out = tmp_path / "run"
    result = _drake_hds("simulate", "obstacle", "--no-progress", "--out", out,
                        "--set", "objects.book.position=[0.79, -0.4, 0.87]")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert re.search(r"objects.book.position: expected a start pose of book clear of the other "
                     r"bodies, got one 5\.0 mm inside obstacle::", lines[0]), lines[0]
    assert not out.exists()
    # Resting on the table (about 0 mm) is clear.
    scenario = load_scenario("obstacle")
    built = build_scenario_diagram(scenario, log_signals=False)
    initialize_context(scenario, built.scene, built.diagram.CreateDefaultContext())


@pytest.mark.slow
def test_a_run_stops_once_the_book_is_off_the_table(tmp_path):
    """With stop_when's off_table, the push of the test above ends the run within one check
    (10 ms) of the book's leaving the table, after the push's window; the summary says why."""
    scenario = load_scenario("undisturbed", [
        "duration=1.5", "activation_time=.inf", "stop_when={lifted_for: null, off_table: true}",
        "disturbances=[{body: book, start: 0.0, duration: 0.1, force: [0, -20, 0]}]"])
    summary = run_scenario(scenario, out_dir=tmp_path, progress=False, figures=False)
    left = summary["left_table"]
    assert left is not None and summary["success"] is False
    assert summary["stopped"] == {"time": summary["sim_time"], "reason": "off the table"}
    assert left <= summary["sim_time"] <= max(left, 0.1) + 0.011


def test_stop_when_is_checked_with_the_scenario():
    with pytest.raises(InputError, match=r"stop_when.lifted_for: expected null or a time >= 0"):
        load_scenario("undisturbed", ["stop_when={lifted_for: -1}"])


def test_a_run_validates_its_scenario_once_and_sets_its_start_state_once(tmp_path, monkeypatch):
    """load_scenario validates; the build passes over the loaded scenario, and the run sets
    the start state before it writes anything and not again in the loop."""
    import drake_hds.scenario.run as run_module

    validated, started = [], []
    validate, initialize = Scenario.validate, run_module.initialize_context

    def counting_validate(self, *args, **kwargs):
        validated.append(self.name)
        return validate(self, *args, **kwargs)

    def counting_initialize(*args, **kwargs):
        started.append(args[0].name)
        return initialize(*args, **kwargs)

    monkeypatch.setattr(Scenario, "validate", counting_validate)
    monkeypatch.setattr(run_module, "initialize_context", counting_initialize)
    scenario = load_scenario("undisturbed", ["duration=0.05", "activation_time=.inf",
                                             "predictor.enabled=false"])
    assert validated == ["undisturbed"]
    run_scenario(scenario, out_dir=tmp_path / "out", progress=False, figures=False)
    assert validated == ["undisturbed"]
    assert started == ["undisturbed"]


def test_a_scenario_changed_after_loading_is_validated_again():
    scenario = load_scenario("undisturbed")
    scenario.log_period = 0.0045
    with pytest.raises(InputError, match=r"^scenario: log_period: expected a whole number"):
        build_scenario_diagram(scenario, log_signals=False)
    scenario = load_scenario("undisturbed")
    scenario.predictor.period = -1.0
    with pytest.raises(InputError, match=r"^scenario: predictor\.period"):
        build_scenario_diagram(scenario, log_signals=False)
