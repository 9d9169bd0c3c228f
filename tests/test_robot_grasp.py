"""Physics grasp test: joint-space PD + gravity compensation closes the hand on the upright book
and lifts it; friction alone holds it.  Expected values: the book's weight m g from the model,
compared with the wrist F/T reaction change; heights from the book's initial pose."""

import numpy as np
import pytest
from pydrake.multibody.tree import QuaternionFloatingJoint
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_hds.robot import (
    GraspPlanConfig,
    add_frontal_grasp_demo,
    add_robot_scene,
    hand_contact_forces,
    set_default_robot_configuration,
    wrist_wrench_in_world,
)


@pytest.fixture(scope="module")
def grasp_run():
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    set_default_robot_configuration(scene)
    config = GraspPlanConfig()
    _, times = add_frontal_grasp_demo(builder, scene=scene, config=config)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant_context = scene.plant.GetMyContextFromRoot(simulator.get_mutable_context())
    samples = []
    for t in np.arange(0.05, times["end"] + 1e-9, 0.05):
        simulator.AdvanceTo(t)
        X_WB = scene.objects["book"].EvalPoseInWorld(plant_context)
        X_WG = scene.hand_frame.CalcPoseInWorld(plant_context)
        samples.append(
            dict(
                t=t,
                p_WB=X_WB.translation().copy(),
                p_GB_W=X_WB.translation() - X_WG.translation(),
                f_wrist_W=wrist_wrench_in_world(scene, plant_context).translational().copy(),
                contacts=hand_contact_forces(scene, plant_context, scene.objects["book"]),
            )
        )
    return scene, times, samples


def _window(samples, t0, t1):
    return [s for s in samples if t0 <= s["t"] <= t1 + 1e-9]


def test_book_is_a_free_body_with_no_constraint_to_the_hand(grasp_run):
    scene, _, _ = grasp_run
    plant = scene.plant
    book = scene.objects["book"]
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(book.model_instance())]
    assert len(joints) == 1 and isinstance(joints[0], QuaternionFloatingJoint)
    assert joints[0].child_body().index() == scene.objects["book"].index()
    assert joints[0].parent_body().index() == plant.world_body().index()
    # Only the hand's four couplers (its four <drake:mimic> joints) are constraints: no weld,
    # ball or distance constraint ties the book to anything.
    assert plant.num_constraints() == 4
    assert len(plant.GetConstraintIds()) == 4


def test_book_rises_and_stays_in_hand_for_two_seconds(grasp_run):
    _, times, samples = grasp_run
    z0 = samples[0]["p_WB"][2]
    hold = _window(samples, times["hold"], times["end"])
    assert hold[-1]["t"] - hold[0]["t"] >= 2.0 - 1e-9
    rise = np.array([s["p_WB"][2] - z0 for s in hold])
    assert np.all(rise >= 0.10), rise.min()
    # Stays in the hand: the book's position relative to the hand frame drifts < 5 mm.
    p_GB = np.array([s["p_GB_W"] for s in hold])
    np.testing.assert_allclose(p_GB, np.broadcast_to(p_GB[0], p_GB.shape), atol=5e-3, rtol=0)


def test_finger_contact_forces_are_nonzero_during_hold(grasp_run):
    _, times, samples = grasp_run
    for s in _window(samples, times["hold"], times["end"]):
        fingers = {name for name in s["contacts"] if "finger" in name}
        # Both sides of the book: F3 opposes F1/F2.
        assert any("finger3" in n for n in fingers), (s["t"], s["contacts"].keys())
        assert any(("finger1" in n) or ("finger2" in n) for n in fingers), s["t"]
        total = sum(np.linalg.norm(f) for f in s["contacts"].values())
        assert total > 5.0, (s["t"], total)
    # Before the fingers close, nothing of the hand touches the book.
    for s in _window(samples, 0.0, times["close"]):
        assert s["contacts"] == {}, (s["t"], s["contacts"])


def test_contact_forces_carry_the_books_weight(grasp_run):
    scene, times, samples = grasp_run
    m_g = scene.objects["book"].default_mass() * -scene.plant.gravity_field().gravity_vector()[2]
    hold = _window(samples, times["hold"] + 1.0, times["end"])
    # Sum over hand bodies of the force on the book, averaged over the last second of the hold:
    # it balances the book's weight (the book is at rest in the hand).
    f = np.mean([sum(s["contacts"].values()) for s in hold], axis=0)
    np.testing.assert_allclose(f, [0.0, 0.0, m_g], atol=0.05 * m_g)


def test_wrist_force_changes_by_the_books_weight(grasp_run):
    scene, times, samples = grasp_run
    m_g = scene.objects["book"].default_mass() * -scene.plant.gravity_field().gravity_vector()[2]
    before = _window(samples, times["wait"] + 0.1, times["close"])
    during = _window(samples, times["hold"] + 1.0, times["end"])
    fz_before = np.mean([s["f_wrist_W"][2] for s in before])
    fz_during = np.mean([s["f_wrist_W"][2] for s in during])
    np.testing.assert_allclose(fz_during - fz_before, m_g, rtol=0.2)
