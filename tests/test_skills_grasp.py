"""The Grasp Box hierarchy on the WAM + BarrettHand under physics (discrete SAP plant).

The only time-based input is the step of the Grasp Box's activation at 0.5 s; the order in
which primitives switch on and off is read from the logged activations (an "on" event is an
upward crossing of 0.5) and compared with the order Table I is designed to produce.
"""

from pathlib import Path

import numpy as np
import pytest

from drake_hds.skills import build_grasp_diagram, load_skill_spec, run_grasp

SPEC = Path(__file__).resolve().parents[1] / "diagrams" / "grasp_box.yaml"


def crossings(t, a):
    """(on times, off times): upward and downward crossings of 0.5, sample by sample."""
    above = a >= 0.5
    on = [t[k] for k in range(1, len(t)) if above[k] and not above[k - 1]]
    off = [t[k] for k in range(1, len(t)) if above[k - 1] and not above[k]]
    return on, off


def book_lowest_point_height(run):
    """Height of the book's lowest corner above the table top, from the logged plant state."""
    scene = run.hierarchy.scene
    plant = scene.plant
    context = plant.CreateDefaultContext()
    t, x = run.log("plant_state")
    corners = np.array(
        [[sx * 0.085, sy * 0.015, sz * 0.12] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    ).T
    low = []
    for k in range(len(t)):
        plant.SetPositionsAndVelocities(context, x[:, k])
        X_WB = scene.book_body.EvalPoseInWorld(context)
        z = (X_WB.rotation().matrix() @ corners + X_WB.translation()[:, None])[2]
        low.append(z.min() - scene.table_top_height)
    return t, np.array(low)


@pytest.fixture(scope="module")
def upright():
    spec = load_skill_spec(SPEC)
    diagram, hierarchy = build_grasp_diagram(spec=spec, scene_name="book_upright")
    return run_grasp(diagram, hierarchy, duration=4.5)


@pytest.fixture(scope="module")
def flat():
    spec = load_skill_spec(SPEC)
    diagram, hierarchy = build_grasp_diagram(spec=spec, scene_name="book_flat")
    return run_grasp(diagram, hierarchy, duration=2.0)


def events(run, name):
    t, a = run.log(f"{name}.activation")
    return crossings(t, a[0])


@pytest.mark.slow
def test_upright_book_grasp_box_chooses_frontal_by_responsibility(upright):
    frontal_on, frontal_off = events(upright, "Frontal")
    assert len(frontal_on) == 1 and frontal_off == []
    assert 0.5 < frontal_on[0] < 1.0  # after the step at 0.5 s
    for other in ("Top", "Slide-and-Grasp"):
        _, a = upright.log(f"{other}.activation")
        assert a.max() < 0.05, other


@pytest.mark.slow
def test_upright_book_events_emerge_in_table_one_order(upright):
    on = {n: events(upright, n)[0] for n in
          ("Pre-Grasp", "Grasp", "Fingers-Open", "Fingers-Close", "Lift")}
    off = {n: events(upright, n)[1] for n in ("Pre-Grasp", "Grasp", "Fingers-Open")}
    for name, times in on.items():
        assert len(times) == 1, (name, times)
    t_on = {n: v[0] for n, v in on.items()}
    # Pre-Grasp and Open together, then Grasp, then Close, then Lift.
    assert abs(t_on["Pre-Grasp"] - t_on["Fingers-Open"]) < 0.05
    assert t_on["Pre-Grasp"] < t_on["Grasp"] < t_on["Fingers-Close"] < t_on["Lift"]
    # Pre-Grasp goes off after Grasp comes on; Open goes off after Close comes on.
    assert off["Pre-Grasp"] and off["Pre-Grasp"][0] > t_on["Grasp"]
    assert off["Fingers-Open"] and off["Fingers-Open"][0] > t_on["Fingers-Close"]
    # Grasp and Close overlap: both above 0.5 from Close's on event to Grasp's off event.
    assert off["Grasp"] and off["Grasp"][0] - t_on["Fingers-Close"] > 0.2
    # Grasp waited for Pre-Grasp: its goal distance is small when Grasp switches on.
    t, g = upright.log("Pre-Grasp.goal_distance")
    assert g[0][np.searchsorted(t, t_on["Grasp"])] < 0.3


@pytest.mark.slow
def test_upright_book_fingers_grip_it_with_the_close_force(upright):
    t, g = upright.log("Fingers-Close.goal_distance")
    t_lift = events(upright, "Lift")[0][0]
    # The Close primitive's goal (grasping force >= its grasp_force) is reached before Lift.
    assert g[0][np.searchsorted(t, t_lift)] < 0.65
    t_low, low = book_lowest_point_height(upright)
    # Until the fingers close the book stands where it stood (lowest point on the table).
    np.testing.assert_allclose(low[t_low < t_lift], 0.0, atol=2e-3)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="the pinch grip at the spine does not yet carry the book: it pivots about the "
    "fingers' pinch axis with its far corner on the table, and rises by about 2 cm only",
)
def test_upright_book_is_lifted_ten_centimetres(upright):
    t, low = book_lowest_point_height(upright)
    assert low[-1] >= 0.10


@pytest.mark.slow
def test_flat_book_grasp_box_chooses_slide_and_grasp_by_responsibility(flat):
    on, _ = events(flat, "Slide-and-Grasp")
    assert len(on) == 1 and 0.5 < on[0] < 1.0
    for other in ("Frontal", "Top"):
        _, a = flat.log(f"{other}.activation")
        assert a.max() < 0.05, other
    # Its sequence starts with Slide-Approach, and nothing of Frontal moves.
    assert events(flat, "Slide-Approach")[0]
    for name in ("Pre-Grasp", "Grasp", "Lift"):
        _, a = flat.log(f"{name}.activation")
        assert a.max() < 0.05, name
