"""Objects by name: a scenario's ``objects``, the skill spec's ``target``, ``--set spec.*`` and
the hull points of round shapes."""

import numpy as np
import pytest
from pydrake.geometry import Cylinder, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from drake_hds.errors import InputError
from drake_hds.scenario import (
    build_scenario_diagram,
    initialize_context,
    load_scenario,
)
from drake_hds.skills.build import hull_points


def test_objects_start_where_the_scenario_says_and_the_rest_where_the_scene_says():
    scenario = load_scenario("undisturbed", ["objects.book.position=[0.75, -0.3, 0.87]",
                                             "objects.book.rpy_deg=[0, 0, 10]"])
    built = build_scenario_diagram(scenario, log_signals=False)
    assert built.target_name == "book"
    context = built.diagram.CreateDefaultContext()
    initialize_context(scenario, built.scene, context)
    plant = built.scene.plant
    X_WB = plant.GetFreeBodyPose(plant.GetMyContextFromRoot(context), built.target)
    np.testing.assert_allclose(X_WB.translation(), [0.75, -0.3, 0.87], atol=1e-12)


def test_an_object_the_scene_does_not_have_is_refused_with_the_key():
    scenario = load_scenario("undisturbed", ["objects.mug.position=[0.7, 0, 0.8]"])
    built = build_scenario_diagram(scenario, log_signals=False)
    context = built.diagram.CreateDefaultContext()
    with pytest.raises(InputError, match=r"objects\.mug: expected one of the objects \['book'\]"):
        initialize_context(scenario, built.scene, context)


@pytest.mark.parametrize("key, new", [
    ("book_position=[0.8, -0.4, 0.87]", "objects.book.position"),
    ("book_rpy_deg=[0, 0, 0]", "objects.book.rpy_deg"),
    ("book_position_noise=0.01", "objects.book.position_noise"),
])
def test_the_old_object_keys_are_refused_naming_the_new_key(key, new):
    with pytest.raises(InputError, match=rf": removed: use {new}$"):
        load_scenario("undisturbed", [key])


def test_a_position_noise_below_zero_is_refused():
    with pytest.raises(InputError, match=r"objects\.book\.position_noise: expected a finite "
                                         r"number >= 0"):
        load_scenario("undisturbed", ["objects.book.position_noise=-0.1"])


def test_set_reaches_the_skill_spec_and_checks_it_as_the_file():
    scenario = load_scenario("undisturbed", ["spec.skills.Frontal.w_p=0", "duration=1"])
    assert scenario.spec_overrides == ["skills.Frontal.w_p=0"]
    built = build_scenario_diagram(scenario, log_signals=False)
    assert built.spec.skills["Frontal"].w_p == 0.0
    assert built.spec.skills["Top"].w_p == 4.0
    with pytest.raises(InputError, match=r"^--set spec\.skills\.Frontal\.w_p=x: "
                                         r"skills\.Frontal\.w_p: expected a number, got 'x'$"):
        load_scenario("undisturbed", ["spec.skills.Frontal.w_p=x"])
    with pytest.raises(InputError, match=r"skills\.Frontal\.wp: unknown key"):
        load_scenario("undisturbed", ["spec.skills.Frontal.wp=1"])


def test_a_target_the_scene_does_not_have_is_refused_naming_the_spec_key():
    scenario = load_scenario("undisturbed", ["spec.target=mug"])
    with pytest.raises(InputError, match=r"grasp_box\.yaml: target: expected one of the objects "
                                         r"\['book'\] of the scene book_upright\.dmd\.yaml, got "
                                         r"'mug'"):
        build_scenario_diagram(scenario, log_signals=False)


def test_hull_points_of_a_cylinder_give_its_top_and_bottom_and_a_sphere_its_poles():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    can = plant.AddRigidBody("can", SpatialInertia.SolidCylinderWithMass(
        0.35, 0.033, 0.12, [0, 0, 1]))
    plant.RegisterCollisionGeometry(can, RigidTransform([0, 0, 0.01]), Cylinder(0.033, 0.12),
                                    "can", CoulombFriction(0.8, 0.8))
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(0.1, 0.02))
    plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(0.02), "ball",
                                    CoulombFriction(0.8, 0.8))
    plant.Finalize()
    p = hull_points(scene_graph, plant, can)
    assert p.shape == (8, 3)
    np.testing.assert_allclose(p[:, 2].min(), -0.05)
    np.testing.assert_allclose(p[:, 2].max(), 0.07)
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 0.033)
    q = hull_points(scene_graph, plant, ball)
    np.testing.assert_allclose(np.sort(q[:, 2])[[0, -1]], [-0.02, 0.02])



def test_the_behaviour_tree_reads_its_stages_beside_the_spec(tmp_path):
    from drake_hds.coordination import BehaviourTree, load_tree_spec, tree_file
    from drake_hds.paths import DIAGRAMS_DIR
    from drake_hds.skills import load_skill_spec

    spec = load_skill_spec(DIAGRAMS_DIR / "grasp_box.yaml")
    assert tree_file(spec) == DIAGRAMS_DIR / "grasp_box.tree.yaml"
    tree = BehaviourTree(spec)
    assert [s.name for s in tree.stages["Frontal"]] == ["reach", "approach", "close", "lift"]
    assert tree.reached["Grasp"] == 0.15 and tree.hold["Grasp"] == 0.5
    copy = tmp_path / "grasp_box.yaml"
    copy.write_text((DIAGRAMS_DIR / "grasp_box.yaml").read_text())
    moved = load_skill_spec(copy)
    with pytest.raises(InputError, match=r"grasp_box\.tree\.yaml: coordinator behaviour_tree: "
                                         r"expected the tree file"):
        BehaviourTree(moved)
    text = (DIAGRAMS_DIR / "grasp_box.tree.yaml").read_text()
    (tmp_path / "grasp_box.tree.yaml").write_text(text.replace("act: [Top-Grasp]", "act: [Grab]"))
    with pytest.raises(InputError, match=r"stage 'descend' of 'Top' names 'Grab'"):
        BehaviourTree(moved)
    (tmp_path / "grasp_box.tree.yaml").write_text(text.replace("Grasp: 0.15", "Grasp: -1"))
    with pytest.raises(InputError, match=r"reached\.Grasp: expected a goal distance > 0"):
        load_tree_spec(tmp_path / "grasp_box.tree.yaml")
