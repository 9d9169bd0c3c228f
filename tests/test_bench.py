"""'drake-hds bench': the physics floor replays the hierarchy's actuation, the figures are
there and sane (no timing is asserted: wall times depend on the machine)."""

import json
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_hds.bench import (
    ActuationRecording,
    build_replay,
    record_actuation,
    run_bench,
    time_segments,
)
from drake_hds.cli import main
from drake_hds.robot import add_robot_scene, set_robot_configuration
from drake_hds.scenario import load_scenario

DURATION = 0.3
SEGMENT_KEYS = ("sim_time", "wall_time", "real_time_factor", "ms_per_step")


def _book_above_finger() -> list[float]:
    """A book position 2.5 cm above F2's distal link in the ready posture: the book falls on
    the hand within 0.1 s, so a short run has both a free and an in-contact segment."""
    scene = add_robot_scene(DiagramBuilder(), scene="book_upright")
    plant = scene.plant
    context = plant.CreateDefaultContext()
    set_robot_configuration(scene, context)
    body = plant.GetBodyByName("bh_finger2_distal", scene.hand)
    geometry = plant.GetCollisionGeometriesForBody(body)[0]
    X = plant.EvalBodyPoseInWorld(context, body) @ (
        scene.scene_graph.model_inspector().GetPoseInFrame(geometry))
    return (X.translation() + [0.0, 0.0, 0.12 + 0.025]).round(4).tolist()


@pytest.fixture(scope="module")
def dropped_book_scenario():
    return load_scenario(
        "undisturbed", [f"objects.book.position={_book_above_finger()}", f"duration={DURATION}",
                        "activation_time=.inf"]
    )


def _positive(value) -> bool:
    return isinstance(value, float) and math.isfinite(value) and value > 0


def test_bench_json_has_the_floor_the_hierarchy_and_their_split(tmp_path,
                                                                dropped_book_scenario):
    scenario_file = tmp_path / "dropped.yaml"
    scenario_file.write_text(
        f"scene: book_upright\n"
        f"objects: {{book: {{position: {dropped_book_scenario.objects['book'].position}}}}}\n"
        f"duration: {DURATION}\nactivation_time: .inf\n"
    )
    out = tmp_path / "bench.json"
    assert main(["bench", "--scenario", str(scenario_file), "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert 0.0 < figures["contact_time"] < 0.15
    for run in ("physics_floor", "hierarchy"):
        for key in ("wall_time", "real_time_factor", "ms_per_step"):
            assert _positive(figures[run][key]), (run, key)
        for segment in ("before_contact", "in_contact"):
            for key in SEGMENT_KEYS:
                assert _positive(figures[run][segment][key]), (run, segment, key)
        split = figures[run]["before_contact"]["sim_time"] + figures[run]["in_contact"][
            "sim_time"]
        assert split == pytest.approx(DURATION)
        assert figures[run]["before_contact"]["sim_time"] == pytest.approx(
            figures["contact_time"])
    for key in ("wall_time", "real_time_factor"):
        assert _positive(figures["plant_alone"][key])
    for key in ("overhead_ratio", "cost_ratio", "overhead_ratio_before_contact",
                "overhead_ratio_in_contact"):
        assert _positive(figures[key]), key
    assert figures["overhead_ratio"] == pytest.approx(
        figures["hierarchy"]["wall_time"] / figures["physics_floor"]["wall_time"])
    # The floor is C++ only and goes through the hierarchy's motion.
    assert figures["physics_floor"]["num_python_systems"] == 0
    assert figures["physics_floor"]["final_position_error"] < 1e-9
    # The predictor (on by default, every 0.1 s from t = 0): 3 updates in 0.3 s, a share of
    # the hierarchy's wall time.
    predictor = figures["predictor"]
    assert predictor["num_predictions"] == 3
    assert predictor["period"] == 0.1 and predictor["horizon"] == 1.0
    assert _positive(predictor["ms_per_horizon"]) and 0.0 < predictor["share"] < 1.0
    assert figures["overhead_ratio_without_predictor"] == pytest.approx(
        figures["overhead_ratio"] * (1.0 - predictor["share"]))


def test_without_contact_the_in_contact_segment_is_empty():
    figures = run_bench(load_scenario("undisturbed", ["activation_time=.inf"]), duration=0.05)
    assert figures["contact_time"] is None
    assert _positive(figures["physics_floor"]["before_contact"]["ms_per_step"])
    assert figures["physics_floor"]["in_contact"]["num_steps"] == 0
    assert "overhead_ratio_in_contact" not in figures


def test_recording_round_trips_and_replays_the_run(tmp_path, dropped_book_scenario):
    recording = record_actuation(dropped_book_scenario)
    h = dropped_book_scenario.plant_config.time_step
    assert recording.time_step == h
    assert recording.actuation.shape == (int(round(DURATION / h)), 11)
    assert recording.generalized_force is None
    path = tmp_path / "recording.npz"
    recording.save(path)
    loaded = ActuationRecording.load(path)
    np.testing.assert_array_equal(loaded.actuation, recording.actuation)
    assert loaded.contact_time == recording.contact_time
    replay = build_replay(dropped_book_scenario, loaded)
    time_segments(replay.simulator, [DURATION], loaded.time_step)
    plant = replay.scene.plant
    q = plant.GetPositions(plant.GetMyContextFromRoot(replay.simulator.get_context()))
    np.testing.assert_allclose(q, recording.final_positions, atol=1e-9, rtol=0)


def test_pushes_are_replayed_as_generalized_forces():
    scenario = load_scenario("undisturbed", [
        "duration=0.1", "activation_time=.inf",
        "disturbances=[{body: book, start: 0.02, duration: 0.05, force: [0.0, 6.0, 0.0], "
        "point: [0.0, 0.0, 0.11]}]",
    ])
    recording = record_actuation(scenario)
    active = np.abs(recording.generalized_force).sum(axis=1) > 0
    assert active.sum() == int(round(0.05 / recording.time_step))
    replay = build_replay(scenario, recording)
    time_segments(replay.simulator, [0.1], recording.time_step)
    plant = replay.scene.plant
    q = plant.GetPositions(plant.GetMyContextFromRoot(replay.simulator.get_context()))
    np.testing.assert_allclose(q, recording.final_positions, atol=1e-9, rtol=0)
