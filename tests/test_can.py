"""The can: a second object with its own skill, written as data only (docs/can.md).

The model (models/scene/can.sdf), its scene (models/scenes/can_upright.dmd.yaml), its skill
(diagrams/can.yaml), its behaviour-tree stages (diagrams/can.tree.yaml) and its scenario
(diagrams/scenarios/can.yaml) load through the same code as the book's; under physics the
skill lifts the can at stated poses of its workspace.
"""

from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Cylinder

from drake_hds.coordination.behaviour_tree import BehaviourTree, load_tree_spec, tree_file
from drake_hds.scenario import build_scenario_diagram, load_scenario, run_scenario
from drake_hds.skills import load_skill_spec

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
SIDE_WRAP = ["Pre-Grasp", "Grasp", "Fingers-Open", "Fingers-Close", "Lift"]


def test_the_can_spec_tree_and_scene_load_and_the_scene_has_the_can():
    spec = load_skill_spec(DIAGRAMS / "can.yaml")
    assert spec.root == "Grasp-Can" and spec.target == "can"
    assert spec.skills["Grasp-Can"].children == ["Side-Wrap"]
    assert spec.skills["Side-Wrap"].children == SIDE_WRAP
    tree = load_tree_spec(tree_file(spec))
    assert Path(tree.source).name == "can.tree.yaml"
    assert [s.name for s in tree.stages["Side-Wrap"]] == ["reach", "approach", "close", "lift"]
    BehaviourTree(spec)  # the stages name primitive children of Side-Wrap
    scenario = load_scenario("can")
    assert scenario.scene == "can_upright" and scenario.skill_spec == "can.yaml"
    assert scenario.predictor.enabled
    built = build_scenario_diagram(scenario, log_signals=False)
    assert list(built.scene.objects) == ["can"]
    assert built.target_name == "can"
    body = built.scene.objects["can"]
    assert body.default_mass() == pytest.approx(0.35)
    # The uniform cylinder's inertia of the file's comment, about its centre.
    m, r, h = 0.35, 0.033, 0.12
    inertia = body.default_rotational_inertia()
    np.testing.assert_allclose(inertia.get_moments(),
                               [m * (3 * r**2 + h**2) / 12] * 2 + [m * r**2 / 2], rtol=1e-4)
    inspector = built.scene.scene_graph.model_inspector()
    (geometry,) = built.scene.plant.GetCollisionGeometriesForBody(body)
    shape = inspector.GetShape(geometry)
    assert isinstance(shape, Cylinder)
    assert (shape.radius(), shape.length()) == pytest.approx((0.033, 0.12))


# Two stated poses of docs/can.md's table: the scene's pose and the workspace's near corner.
POSES = [[0.80, -0.40, 0.81], [0.72, -0.30, 0.81]]


@pytest.mark.slow
@pytest.mark.parametrize("position", POSES, ids=["scene-pose", "near-corner"])
def test_the_can_is_lifted_at_stated_poses(tmp_path, position):
    scenario = load_scenario("can", [f"objects.can.position={position}",
                                     "stop_when={lifted_for: 1.0}"])
    summary = run_scenario(scenario, out_dir=tmp_path / "run", progress=False, figures=False)
    assert summary["success"] is True, summary
    assert summary["skill"] == "Side-Wrap"
    assert summary["lift_time"] is not None and summary["lift_time"] < 4.5
    assert summary["final_object_height"] >= 0.10
    assert len(summary["fingers_in_contact"]) >= 2
    assert summary["left_table"] is None and summary["dropped"] is False
