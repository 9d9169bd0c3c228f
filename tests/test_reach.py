"""The arm's reach: measured on its kinematics, responsibilities that fall off beyond it, and a
run that ends ``out_of_reach`` with the arm back at its ready posture."""

import numpy as np
import pytest
from pydrake.geometry import SceneGraphInspector
from pydrake.systems.framework import DiagramBuilder

from drake_hds.primitives import ReachResponsibility
from drake_hds.primitives.laws import Responsibility
from drake_hds.robot import READY_Q_ARM, add_robot_scene, measure_reach, set_robot_configuration

# The WAM's kinematics (models/wam/wam7.sdf, BarrettHand bh280.sdf): the shoulder (J1 and J2
# axes) 0.346 m above the base; upper arm 0.55 m with a 0.045 m elbow offset, forearm 0.3 m
# with the same offset back; the wrist's tool plate 0.06 m beyond J6; the hand's grasp centre
# 0.13 m above its base, which sits on the F/T sensor (bh280.sdf) on the plate.
SHOULDER_HEIGHT = 0.75 + 0.346


@pytest.fixture(scope="module")
def scene():
    return add_robot_scene(DiagramBuilder(), scene="book_upright")


def test_the_reach_is_the_farthest_the_grasp_centre_gets_from_the_shoulder(scene):
    plant = scene.plant
    shoulder = plant.GetFrameByName("wam_link1")
    reach = measure_reach(plant, shoulder, scene.hand_frame)
    np.testing.assert_allclose(reach.center, [0.0, 0.0, SHOULDER_HEIGHT], atol=1e-9)
    # Another way: a dense random sample of configurations within the limits never gets
    # farther, and its best comes within 5 cm of the measured reach.
    rng = np.random.default_rng(1)
    context = plant.CreateDefaultContext()
    q0 = plant.GetPositions(context)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    arm = [j.position_start() for j in scene.arm_joints]
    best = 0.0
    for _ in range(3000):
        q = q0.copy()
        q[arm] = rng.uniform(lower[arm], upper[arm])
        plant.SetPositions(context, q)
        best = max(best, np.linalg.norm(
            scene.hand_frame.CalcPoseInWorld(context).translation() - reach.center))
    assert best <= reach.radius + 1e-9
    assert best > reach.radius - 0.05
    # At the measured configuration the distance is the reach, and the arm is nearly straight
    # (the elbow bends only to line up the 0.045 m offsets).
    plant.SetPositions(context, reach.q)
    np.testing.assert_allclose(np.linalg.norm(
        scene.hand_frame.CalcPoseInWorld(context).translation() - reach.center),
        reach.radius, rtol=1e-9)
    assert 1.0 < reach.radius < 1.15
    # The ready posture is well inside it.
    set_robot_configuration(scene, context, q_arm=READY_Q_ARM)
    assert np.linalg.norm(scene.hand_frame.CalcPoseInWorld(context).translation()
                          - reach.center) < reach.radius - 0.3


def test_a_reach_responsibility_is_a_smooth_step_at_the_reach_less_its_margin():
    config = ReachResponsibility(center=[0.0, 0.0, 1.0], reach=1.0, margin=0.1, softness=0.02)
    r = Responsibility(config)
    assert r([0.9, 0.0, 1.0]) == pytest.approx(0.5)
    assert r([0.0, 0.0, 1.0]) == pytest.approx(1.0)
    assert r([0.0, 0.92, 1.0]) == pytest.approx(1.0 / (1.0 + np.exp(1.0)))
    assert r([0.0, 0.0, 3.0]) < 1e-20
    with pytest.raises(ValueError, match="measured on the plant"):
        Responsibility(ReachResponsibility(shoulder="arm::wam_link1", tool="hand::x"))
    with pytest.raises(ValueError, match="responsibility.shoulder: expected a frame"):
        ReachResponsibility(shoulder="wam_link1", tool="hand::x").validate()
    with pytest.raises(ValueError, match="responsibility.softness"):
        ReachResponsibility(center=[0, 0, 0], reach=1.0, softness=0.0).validate()


def test_the_built_hierarchy_measures_the_reach_of_every_hand_position_part():
    from drake_hds.scenario import build_scenario_diagram, load_scenario
    from drake_hds.scenario.summary import beyond_reach

    built = build_scenario_diagram(load_scenario("undisturbed"))
    reach = built.hierarchy.reach
    assert "Pre-Grasp.position" in reach and "Slide-Lift.position" in reach
    for body, config in reach.values():
        assert body == "book::book"
        assert config.measured and config.reach == pytest.approx(reach[
            "Pre-Grasp.position"][1].reach)
    # The far corner of the upright workspace is within reach; where the tipped book of
    # out_of_reach lands is not.
    assert not beyond_reach(built, [0.88, -0.50, 0.87])
    assert beyond_reach(built, [0.80, -0.74, 0.765])


def _robot_contacts(scenario_name: str, states: np.ndarray) -> list[tuple[str, str]]:
    """The pairs (robot geometry, other geometry) in contact at any of the plant states
    (nx, K), from the scene's own collision geometry and filters."""
    from drake_hds.scenario import build_scenario_diagram, load_scenario

    built = build_scenario_diagram(load_scenario(scenario_name))
    scene = built.scene
    plant = scene.plant
    context = built.diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    sg_context = scene.scene_graph.GetMyContextFromRoot(context)
    inspector: SceneGraphInspector = scene.scene_graph.model_inspector()
    robot = {scene.arm, scene.hand}

    def model_of(geometry_id):
        return plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id)).model_instance()

    touching = set()
    nq = plant.num_positions()
    for k in range(states.shape[1]):
        plant.SetPositions(plant_context, states[:nq, k])
        query = scene.scene_graph.get_query_output_port().Eval(sg_context)
        for pair in query.ComputePointPairPenetration():
            a, b = model_of(pair.id_A), model_of(pair.id_B)
            if (a in robot) != (b in robot):
                touching.add((inspector.GetName(pair.id_A), inspector.GetName(pair.id_B)))
    return sorted(touching)


@pytest.mark.slow
def test_an_object_pushed_out_of_reach_ends_the_run_with_the_arm_back_at_ready(tmp_path):
    from drake_hds.scenario import load_scenario, run_scenario

    summary = run_scenario(load_scenario("out_of_reach"), out_dir=tmp_path / "out",
                           progress=False, figures=False)
    assert summary["outcome"] == "out_of_reach", summary["events"]
    assert not summary["success"] and summary["left_table"] is None
    # The book lies beyond the reach, and no skill is on at the end.
    final = np.asarray(summary["final_object_position"])
    assert np.linalg.norm(final - [0.0, 0.0, SHOULDER_HEIGHT]) > 1.09
    for skill in ("Frontal", "Top", "Slide-and-Grasp"):
        events = summary["events"][skill]
        assert len(events["off"]) == len(events["on"]), (skill, events)
    # Back at the ready posture, within 0.05 rad on every arm joint.
    assert summary["arm_from_ready"] < 0.05
    # Nothing of the robot touched the table, the floor or the book on the way.
    signals = np.load(tmp_path / "out" / "signals.npz")
    states = signals["plant.state"][:, ::10]
    assert _robot_contacts("out_of_reach", states) == []
