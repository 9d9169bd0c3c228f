"""The predictor (paper Section III-C, Eq. 11, Fig. 7): its robot model, its cost, its
look-ahead against the live run, and its effect on the skill choice."""

import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from spec_edits import GATED, WITHOUT_COST_INHIBITION

import drake_hds.prediction.predictor as predictor_module
import drake_hds.skills.build as build_module
from drake_hds.prediction import KinematicRobot, Lookahead, PredictionCost, PredictorConfig
from drake_hds.robot import FRONTAL_PRE_GRASP_Q_ARM, MODELS_DIR, POSTURES, add_robot_scene
from drake_hds.scenario import (
    DIAGRAMS_DIR,
    SCENARIOS_DIR,
    build_scenario_diagram,
    effective_controller_config,
    initialize_context,
    load_scenario,
    make_simulator,
    resolve_skill_spec,
    run_scenario,
)
from drake_hds.skills import load_skill_spec
from drake_hds.skills.build import grasped_bodies, hand_couplings

OBSTACLE = SCENARIOS_DIR / "obstacle.yaml"


def _drake_hds(*args):
    return subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", *map(str, args)],
        capture_output=True, text=True, check=False, timeout=600,
    )


# ------------------------------------------------------------------------------------------
# Configuration.


@pytest.mark.parametrize(
    "override, message",
    [
        ("predictor.period=0", "predictor.period: expected a finite number > 0, got 0.0"),
        ("predictor.horizon=-1", "predictor.horizon: expected a finite number > 0, got -1.0"),
        ("predictor.horizon=0.05",
         "predictor.horizon: expected at least the period (0.1 s), got 0.05"),
        ("predictor.step=0", "predictor.step: expected a finite number > 0, got 0.0"),
        ("predictor.period=0.1005", "predictor.period: expected a whole number of plant steps "
         "(plant_config.time_step = 0.001 s), got 0.1005"),
        ("predictor.robot_model=ghost",
         "predictor.robot_model: expected one of ['kinematic', 'dynamic'], got 'ghost'"),
    ],
    ids=["period", "horizon", "horizon-below-period", "step", "period-between-steps",
         "robot-model"],
)
def test_bad_predictor_config_is_one_line_and_exit_2(tmp_path, override, message):
    out = tmp_path / "out"
    result = _drake_hds("simulate", "obstacle", "--set", override, "--out", out,
                        "--no-progress")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert lines == [
        f"drake-hds: error: {OBSTACLE} with the --set overrides: {message}"
    ], result.stderr
    assert not out.exists() or not any(out.iterdir()), "nothing is written on bad input"


def test_a_scenario_that_names_the_removed_hierarchy_key_is_told_what_replaced_it(tmp_path):
    path = tmp_path / "old.yaml"
    path.write_text("name: old\nhierarchy: lean\n")
    with pytest.raises(ValueError, match=r"old.yaml: hierarchy: removed: the hierarchy has one "
                                         r"build now"):
        load_scenario(path)
    with pytest.raises(ValueError, match=r"--set hierarchy=python: hierarchy: removed"):
        load_scenario("undisturbed", ["hierarchy=python"])


# ------------------------------------------------------------------------------------------
# The kinematic robot model.


def test_kinematic_robot_integrates_accelerations_and_moves_the_coupled_joints():
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    plant = scene.plant
    robot = KinematicRobot(
        plant, arm_joints=scene.arm_joints, hand_joints=scene.hand_actuated_joints,
        couplings=hand_couplings(scene),
    )
    context = robot.CreateDefaultContext()
    rng = np.random.default_rng(0)
    nq, nv = plant.num_positions(), plant.num_velocities()
    x = rng.uniform(-0.5, 0.5, nq + nv)
    joints = [*scene.arm_joints, *scene.hand_actuated_joints]
    for joint in joints:  # inside the position limits, where nothing saturates
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        x[joint.position_start()] = rng.uniform(lower + 0.2, upper - 0.2)
    robot.SetFromPlantState(context, x)
    n = robot.num_controlled_joints
    vdot = rng.uniform(-1.0, 1.0, n)
    robot.get_acceleration_input_port().FixValue(context, vdot)
    # d/dt [q_R; v_R] = [v_R; vdot_R].
    xdot = robot.EvalTimeDerivatives(context).CopyToVector()
    v_R = np.array([x[nq + j.velocity_start()] for j in joints])
    np.testing.assert_allclose(xdot, np.concatenate([v_R, vdot]), rtol=0, atol=0)
    # Move the state; the output follows, the followers by ratio times their leader's
    # displacement, and everything else keeps its position at rest.
    dq = rng.uniform(-0.1, 0.1, n)
    state = context.get_mutable_continuous_state_vector()
    state.SetFromVector(state.CopyToVector() + np.concatenate([dq, np.zeros(n)]))
    out = robot.get_plant_state_output_port().Eval(context)
    for k, joint in enumerate(joints):
        assert out[joint.position_start()] == pytest.approx(x[joint.position_start()] + dq[k])
    for follower, leader, ratio in hand_couplings(scene):
        k = next(i for i, j in enumerate(joints) if j.index() == leader.index())
        assert out[follower.position_start()] == pytest.approx(
            x[follower.position_start()] + ratio * dq[k])
        assert out[nq + follower.velocity_start()] == pytest.approx(
            ratio * x[nq + leader.velocity_start()])
    book = scene.objects["book"]
    qs, vs = book.floating_positions_start(), book.floating_velocities_start_in_v()
    np.testing.assert_array_equal(out[qs : qs + 7], x[qs : qs + 7])
    np.testing.assert_array_equal(out[nq + vs : nq + vs + 6], np.zeros(6))


def test_kinematic_robot_stops_at_the_limits():
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    plant = scene.plant
    joints = [*scene.arm_joints, *scene.hand_actuated_joints]
    n = len(joints)
    robot = KinematicRobot(
        plant, arm_joints=scene.arm_joints, hand_joints=scene.hand_actuated_joints,
        couplings=hand_couplings(scene), acceleration_limits=np.full(n, 5.0),
        velocity_limits=np.full(n, 1.0),
    )
    context = robot.CreateDefaultContext()
    nq = plant.num_positions()
    x = np.zeros(nq + plant.num_velocities())
    j2 = scene.arm_joints[1]
    upper = j2.position_upper_limits()[0]
    x[j2.position_start()] = upper + 0.1  # beyond the limit, moving outwards
    x[nq + j2.velocity_start()] = 2.0
    robot.SetFromPlantState(context, x)
    robot.get_acceleration_input_port().FixValue(context, np.full(n, 100.0))
    xdot = robot.EvalTimeDerivatives(context).CopyToVector()
    assert xdot[1] == 0.0 and xdot[n + 1] == 0.0, "stopped at the mechanical stop"
    # Elsewhere: the acceleration clipped to 5, the velocity (0) within its limit.
    np.testing.assert_array_equal(np.delete(xdot[n:], 1), np.full(n - 1, 5.0))
    out = robot.get_plant_state_output_port().Eval(context)
    assert out[j2.position_start()] == upper and out[nq + j2.velocity_start()] == 1.0


# ------------------------------------------------------------------------------------------
# The cost.


def _cost_on(scene_name, *, exclude_grasped: bool = True):
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scene_name)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    spec = load_skill_spec(DIAGRAMS_DIR / "grasp_box.yaml")
    grasped = grasped_bodies(spec, scene.plant)
    cost = PredictionCost(
        scene.plant, scene.scene_graph, robot_models=[scene.arm, scene.hand],
        grasped_bodies=grasped.values() if exclude_grasped else [],
        limit_joints=scene.arm_joints, collision_margin=0.03, joint_limit_margin=0.03,
    )
    cost.ApplyFilters(scene.scene_graph.GetMyMutableContextFromRoot(context))
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)

    def evaluate(q_arm, p_WBook=None):
        for joint, q in zip(scene.arm_joints, q_arm, strict=True):
            joint.set_angle(plant_context, q)
        if p_WBook is not None:
            scene.plant.SetFreeBodyPose(plant_context, scene.objects["book"],
                                        RigidTransform(p_WBook))
        query = scene.scene_graph.get_query_output_port().Eval(
            scene.scene_graph.GetMyContextFromRoot(context))
        return cost.Evaluate(query, scene.plant.GetPositions(plant_context))

    return scene, plant_context, evaluate


def _hand_at(scene, plant_context, q_arm) -> np.ndarray:
    for joint, q in zip(scene.arm_joints, q_arm, strict=True):
        joint.set_angle(plant_context, q)
    return scene.plant.CalcRelativeTransform(
        plant_context, scene.plant.world_frame(), scene.hand_frame).translation()


def test_cost_is_one_in_an_obstacle_and_zero_at_the_grasped_book(tmp_path):
    q = FRONTAL_PRE_GRASP_Q_ARM
    scene, plant_context, free = _cost_on("book_upright")
    p_WH = _hand_at(scene, plant_context, q)
    far = free(q, p_WBook=p_WH + [0.0, 0.0, 1.0])
    assert far.collision == 0.0 and far.total == 0.0 and far.min_distance == np.inf
    # The book at the hand: it is the object of the grasp, so touching it is no cost; with
    # no grasped body excluded, the same pose is a collision.
    assert free(q, p_WBook=p_WH).collision == 0.0
    _, _, unfiltered = _cost_on("book_upright", exclude_grasped=False)
    assert unfiltered(q, p_WBook=p_WH).collision == 1.0
    # A scene with the obstacle box (its frame at the centre of its bottom face, welded to
    # the table top at (0.45, 0, 0.75)) around the hand: a collision; the ready posture,
    # far from it: none.
    text = (MODELS_DIR / "scenes" / "book_upright_obstacle.dmd.yaml").read_text()
    old = "translation: [0.23, -0.4, 0.0]"
    assert text.count(old) == 1
    x, y, z = p_WH - [0.45, 0.0, 0.75 + 0.09]
    blocked_scene = tmp_path / "blocked.dmd.yaml"
    blocked_scene.write_text(text.replace(old, f"translation: [{x}, {y}, {z}]"))
    _, _, blocked = _cost_on(blocked_scene)
    inside = blocked(q)
    assert inside.collision == 1.0 and inside.min_distance <= 0.0
    ready = blocked(POSTURES["ready"])
    assert ready.collision == 0.0 and ready.joint_limit == 0.0


def test_joint_limit_term_ramps_over_the_margin():
    scene, _, evaluate = _cost_on("book_upright")
    j2 = scene.arm_joints[1]
    upper = j2.position_upper_limits()[0]
    q = np.array(POSTURES["ready"], dtype=float)
    for inside, expected in ((0.06, 0.0), (0.015, 0.5), (0.0, 1.0), (-0.1, 1.0)):
        q[1] = upper - inside
        assert evaluate(q).joint_limit == pytest.approx(expected, abs=1e-9), inside


# ------------------------------------------------------------------------------------------
# The look-ahead.


def _live_and_lookahead(name: str, overrides=(), **predictor):
    scenario = load_scenario(name, ["predictor.enabled=false", *overrides])
    built = build_scenario_diagram(scenario, log_signals=False)
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    initialize_context(scenario, built.scene, context)
    simulator.Initialize()
    lookahead = Lookahead(
        load_skill_spec(resolve_skill_spec(scenario)), scenario.scene,
        plant_config=scenario.plant_config,
        controller_config=effective_controller_config(scenario),
        config=PredictorConfig(**predictor),
    )
    return built, simulator, lookahead


def _hand_positions(built, q: np.ndarray) -> np.ndarray:
    plant = built.scene.plant
    work = plant.CreateDefaultContext()
    out = []
    for qk in np.atleast_2d(q):
        plant.SetPositions(work, qk)
        out.append(plant.CalcRelativeTransform(
            work, plant.world_frame(), built.scene.hand_frame).translation())
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("robot_model", ["kinematic", "dynamic"])
def test_prediction_of_the_hand_matches_the_live_run(robot_model):
    """With nothing in the way, the hand 0.5 s ahead as predicted from t = 0.8 s (Frontal's
    reach, the hand's fastest motion) is where the live run then takes it, within 2.5 cm: a
    tenth of the 25-30 cm the hand travels in that half second. The copy runs the same
    equations; what differs is the robot model (no effort limits, no tracking error of the
    inverse dynamics, a 10 ms step, the capped task gains)."""
    built, simulator, lookahead = _live_and_lookahead("undisturbed", robot_model=robot_model)
    plant = built.scene.plant
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    t0, ahead = 0.8, 0.5
    simulator.AdvanceTo(t0)
    x0 = plant.get_state_output_port().Eval(plant_context).copy()
    prediction = lookahead.Predict(
        x0, built.hierarchy.GetStateVector(context), 1.0,
        plant.get_contact_results_output_port().Eval(plant_context), record=True,
    )
    k = int(np.argmin(np.abs(prediction.times - ahead)))
    simulator.AdvanceTo(t0 + ahead)
    nq = plant.num_positions()
    live = _hand_positions(built, plant.GetPositions(plant_context))[0]
    predicted = _hand_positions(built, prediction.plant_states[k, :nq])[0]
    start = _hand_positions(built, x0[:nq])[0]
    travel = np.linalg.norm(live - start)
    assert travel > 0.2, f"the hand moved {travel:.3f} m: not the reach this test is about"
    error = np.linalg.norm(predicted - live)
    assert error < 0.025, f"predicted hand {error * 100:.1f} cm from the live one"
    assert prediction.cost == 0.0


def test_copy_and_live_hierarchy_come_from_one_builder(monkeypatch):
    original = build_module.BuildSkillHierarchyDiagram
    assert predictor_module.BuildSkillHierarchyDiagram is original
    calls = []

    def recording(spec, scene, **kwargs):
        built = original(spec, scene, **kwargs)
        calls.append((spec, scene, kwargs, built))
        return built

    monkeypatch.setattr(build_module, "BuildSkillHierarchyDiagram", recording)
    monkeypatch.setattr(predictor_module, "BuildSkillHierarchyDiagram", recording)
    built = build_scenario_diagram(load_scenario("obstacle"), log_signals=False)
    assert len(calls) == 2
    (live_spec, live_scene, _, live), (copy_spec, copy_scene, copy_kwargs, copy) = calls
    assert live is built.hierarchy
    assert copy is built.predictor.lookahead.hierarchy
    assert copy_spec is live_spec
    assert copy_scene.scene_file == live_scene.scene_file
    assert copy_scene.plant is not live_scene.plant, "the copy has a robot model of its own"
    assert copy.StateLayout() == live.StateLayout()
    # The same systems (the live one built without logging outputs here, as the copy always
    # is); the copy has no predictor inside.
    assert [s.get_name() for s in copy.diagram.GetSystems()] == [
        s.get_name() for s in live.diagram.GetSystems()
    ]
    assert not any("predictor" in s.get_name() for s in copy.diagram.GetSystems())
    assert copy_kwargs["logging_outputs"] is False


@pytest.mark.slow
def test_predicted_cost_rises_ahead_of_a_real_collision(tmp_path):
    """The obstacle scene with a spec whose skills ignore C: Frontal reaches into the
    obstacle, and C rises well before the robot touches it."""
    scenario = load_scenario("obstacle", [
        *WITHOUT_COST_INHIBITION, "duration=2.2",
    ])
    summary = run_scenario(scenario, out_dir=tmp_path / "out", progress=False)
    touch, rise = summary["robot_obstacle_contact"], summary["predicted_cost_rise_time"]
    assert touch is not None, "Frontal was expected to run into the obstacle"
    assert rise is not None and rise < touch - 0.3, (rise, touch)
    signals = np.load(tmp_path / "out" / "signals.npz")
    assert {"predicted_cost", "predicted_first_collision_time"} <= set(signals)
    t, first = signals["t"], signals["predicted_first_collision_time"]
    # The predicted time to contact at the rise points at the real contact, within 0.2 s.
    k = int(np.flatnonzero(t >= rise)[0])
    assert np.isfinite(first[k]) and abs(t[k] + first[k] - touch) < 0.2, (t[k], first[k], touch)


@pytest.mark.slow
def test_obstacle_switches_to_top_without_touching_it(tmp_path):
    summary = run_scenario(load_scenario("obstacle"), out_dir=tmp_path, progress=False)
    assert summary["success"] is True, summary
    assert summary["skill"] == "Top"
    assert summary["robot_obstacle_contact"] is None
    assert summary["min_obstacle_distance"] > 0.0
    assert summary["predicted_cost_rise_time"] is not None
    # Frontal came on first and was switched off by the cost before Top came on.
    events = summary["events"]
    assert events["Frontal"]["on"][0] < summary["predicted_cost_rise_time"]
    assert events["Frontal"]["off"][0] < events["Top"]["on"][0]
    assert (tmp_path / "Grasp-Box.predicted_cost.png").is_file()
    assert json.loads((tmp_path / "summary.json").read_text()) == summary


#: An obstacle pose (the book 1.3 cm further from the box and 1.9 cm nearer the robot's
#: centre line than the scene's) where Pre-Grasp comes on just before the predicted cost
#: switches Frontal off
#: (benchmarks/results/coordinators_obstacle.md, trial 5).
LATE_SWITCH = ["objects.book.position.0=0.8132", "objects.book.position.1=-0.3813", "duration=2.5"]


@pytest.mark.slow
@pytest.mark.parametrize("gated", [False, True], ids=["paper", "gated"])
def test_gated_children_stop_the_reach_when_the_cost_switches_frontal_off(tmp_path, gated):
    """At this pose Frontal is switched off just after Pre-Grasp came on. With the paper's
    f(u_i), Pre-Grasp's self-sustained neuron keeps it on and the hand runs into the box;
    with gate_children in the sequence skills it goes off with Frontal, and nothing touches
    the box."""
    overrides = list(LATE_SWITCH)
    if gated:
        overrides += GATED
    summary = run_scenario(load_scenario("obstacle", overrides), out_dir=tmp_path / "out",
                           progress=False)
    events = summary["events"]
    frontal_off = events["Frontal"]["off"][0]
    pre_grasp = events["Pre-Grasp"]
    if gated:
        # Gated, Pre-Grasp rises only with Frontal (a_AD f(u)), so at this pose it may not
        # even reach 0.6 before the switch; it is never on after Frontal went off.
        assert len(pre_grasp["off"]) == len(pre_grasp["on"])
        assert all(t_on < frontal_off for t_on in pre_grasp["on"])
        assert all(t_off <= frontal_off for t_off in pre_grasp["off"])
        assert summary["robot_obstacle_contact"] is None
        assert summary["min_obstacle_distance"] > 0.05
    else:
        assert pre_grasp["on"][0] < frontal_off
        # Still on at least 0.5 s after Frontal went off (or to the end of the run).
        pre_grasp_off = (events["Pre-Grasp"]["off"] or [summary["sim_time"]])[0]
        assert pre_grasp_off > frontal_off + 0.5
        assert summary["robot_obstacle_contact"] is not None
