"""The named arm postures: the ready posture keeps the open hand away from the book anywhere in
the workspace, inside the joint limits and clear of the table; the frontal pre-grasp of the
book_upright scene stays available for the controller tests."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from drake_hds.robot import (
    FRONTAL_PRE_GRASP_Q_ARM,
    POSTURES,
    READY_Q_ARM,
    add_robot_scene,
    set_robot_configuration,
    solve_arm_ik,
)

BOOK_HALF_EXTENTS = np.array([0.085, 0.015, 0.12])
CLEARANCE = 0.30
JOINT_MARGIN = 0.3
# Book poses of the workspace (centre x, y, z; roll, yaw in deg): the corners and the centre of
# each region at the yaw extremes and at zero yaw.  Upright: +z up.  Flat: rpy [90, 0, yaw].
UPRIGHT_POSES = [
    (x, y, 0.87, 0.0, yaw)
    for x, y in [(0.72, -0.50), (0.72, -0.30), (0.88, -0.50), (0.88, -0.30), (0.80, -0.40)]
    for yaw in (-20.0, 0.0, 20.0)
]
FLAT_POSES = [
    (x, y, 0.765, 90.0, yaw)
    for x, y in [(0.55, -0.40), (0.55, -0.10), (0.80, -0.40), (0.80, -0.10), (0.675, -0.25)]
    for yaw in (-20.0, 0.0, 20.0)
]
WORKSPACE = UPRIGHT_POSES + FLAT_POSES


def _book_pose(x, y, z, roll_deg, yaw_deg):
    return RigidTransform(RollPitchYaw(np.deg2rad([roll_deg, 0.0, yaw_deg])), [x, y, z])


class _Scene:
    """The book_upright scene in a diagram, so that SceneGraph answers distance queries."""

    def __init__(self):
        builder = DiagramBuilder()
        self.scene = add_robot_scene(builder, scene="book_upright")
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant = self.scene.plant
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.scene_graph_context = self.scene.scene_graph.GetMyContextFromRoot(self.context)
        plant = self.plant
        self.hand_geometries = [
            g
            for b in plant.GetBodyIndices(self.scene.hand)
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))
        ]
        (self.book_geometry,) = plant.GetCollisionGeometriesForBody(self.scene.objects["book"])

    def set(self, q_arm, X_WB=None):
        set_robot_configuration(self.scene, self.plant_context, q_arm=q_arm, q_hand=np.zeros(4))
        if X_WB is not None:
            self.plant.SetFreeBodyPose(self.plant_context, self.scene.objects["book"], X_WB)

    def query(self):
        return self.scene.scene_graph.get_query_output_port().Eval(self.scene_graph_context)

    def hand_book_distance(self, q_arm, X_WB):
        """Signed distance between the open hand's collision geometry and the book's box."""
        self.set(q_arm, X_WB)
        query = self.query()
        return min(
            query.ComputeSignedDistancePairClosestPoints(g, self.book_geometry).distance
            for g in self.hand_geometries
        )

    def fingertip_book_distances(self, q_arm, X_WB):
        """Signed distances between each finger's distal capsule and the book's box."""
        self.set(q_arm, X_WB)
        query = self.query()
        distal = [
            self.plant.GetCollisionGeometriesForBody(
                self.plant.GetBodyByName(f"bh_finger{k}_distal", self.scene.hand)
            )[0]
            for k in (1, 2, 3)
        ]
        return np.array(
            [
                query.ComputeSignedDistancePairClosestPoints(g, self.book_geometry).distance
                for g in distal
            ]
        )

    def hand_points(self, q_arm):
        """World positions of the grasp frame and the three fingertip frames."""
        self.set(q_arm)
        frames = [self.scene.hand_frame] + [
            self.plant.GetFrameByName(f"bh_finger{k}_tip", self.scene.hand) for k in (1, 2, 3)
        ]
        return np.array([f.CalcPoseInWorld(self.plant_context).translation() for f in frames])


@pytest.fixture(scope="module")
def world():
    return _Scene()


def _point_box_distance(p_W, X_WB):
    """Distance from world points (n, 3) to the book's box at X_WB (numpy only)."""
    R = X_WB.rotation().matrix()
    p_B = (np.asarray(p_W) - X_WB.translation()) @ R
    outside = np.maximum(np.abs(p_B) - BOOK_HALF_EXTENTS, 0.0)
    return np.linalg.norm(outside, axis=1)


def test_postures_name_the_ready_posture_and_the_scene_starts_in_it(world):
    assert set(POSTURES) == {"ready"}
    for q in POSTURES.values():
        assert q.shape == (7,) and np.all(np.isfinite(q))
    np.testing.assert_array_equal(POSTURES["ready"], READY_Q_ARM)
    np.testing.assert_array_equal(world.scene.nominal_q_arm, READY_Q_ARM)
    # The constants are read-only; the scene holds its own copy.
    with pytest.raises(ValueError, match="read-only"):
        READY_Q_ARM[0] = 0.0
    assert world.scene.nominal_q_arm.flags.writeable


@pytest.mark.parametrize(
    "pose", WORKSPACE, ids=lambda p: "x{}_y{}_r{}_yaw{}".format(*p[:2], *p[3:])
)
def test_ready_hand_geometry_is_30_cm_from_the_book(world, pose):
    X_WB = _book_pose(*pose)
    assert world.hand_book_distance(READY_Q_ARM, X_WB) >= CLEARANCE


def test_ready_grasp_frame_and_fingertips_are_30_cm_from_the_book_box(world):
    """The same bound from point-box distances computed here (numpy, no SceneGraph)."""
    p_W = world.hand_points(READY_Q_ARM)
    distances = np.array([_point_box_distance(p_W, _book_pose(*pose)) for pose in WORKSPACE])
    assert distances.shape == (len(WORKSPACE), 4)
    assert distances.min() >= CLEARANCE
    # SceneGraph agrees: a fingertip frame, (0.05, 0.0095, 0) in its distal link, is 3.8 mm
    # outside the distal capsule (radius 0.01 about x in [0.01, 0.04]) and 5.12 cm from its
    # farthest point, so the capsule's distance lies within those bounds of the frame's.
    for pose, d_points in zip(WORKSPACE, distances, strict=True):
        d_tips = world.fingertip_book_distances(READY_Q_ARM, _book_pose(*pose))
        assert np.all(d_tips <= d_points[1:] + 0.0038)
        assert np.all(d_tips >= d_points[1:] - 0.0512)


def test_the_clearance_check_rejects_the_frontal_pre_grasp(world):
    """A posture near the book really fails both checks."""
    X_WB = _book_pose(0.8, -0.4, 0.87, 0.0, 0.0)
    assert world.hand_book_distance(FRONTAL_PRE_GRASP_Q_ARM, X_WB) < CLEARANCE
    assert _point_box_distance(world.hand_points(FRONTAL_PRE_GRASP_Q_ARM), X_WB).min() < CLEARANCE


def test_ready_posture_is_inside_the_joint_limits_by_0_3_rad(world):
    joints = world.scene.arm_joints
    lo = np.array([j.position_lower_limits()[0] for j in joints])
    hi = np.array([j.position_upper_limits()[0] for j in joints])
    assert np.all(READY_Q_ARM >= lo + JOINT_MARGIN)
    assert np.all(READY_Q_ARM <= hi - JOINT_MARGIN)


def test_ready_posture_touches_neither_the_table_nor_itself(world):
    far = RigidTransform([5.0, 5.0, 5.0])
    world.set(READY_Q_ARM, far)
    query = world.query()
    assert not query.HasCollisions()
    # 2 cm clearance between all pairs the plant does not filter (the book is out of the way).
    pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.05)
    assert pairs, "expected the open fingers' 3 cm gaps within 5 cm"
    assert min(p.distance for p in pairs) >= 0.02
    # The hand is raised in front of the robot, above the table.
    p_W = world.hand_points(READY_Q_ARM)
    table = world.scene.table_top_height
    assert np.all(p_W[:, 2] >= table + CLEARANCE)
    assert 0.2 <= p_W[0, 0] <= 0.5 and abs(p_W[0, 1]) <= 0.1


def test_ready_posture_holds_against_gravity_with_small_torques(world):
    """Static joint torques below 30 % of each arm actuator's effort limit."""
    world.set(READY_Q_ARM)
    tau_g = world.plant.CalcGravityGeneralizedForces(world.plant_context)
    arm_v = world.scene.arm_velocity_indices
    effort = np.array(
        [
            world.plant.get_joint_actuator(a).effort_limit()
            for a in world.plant.GetJointActuatorIndices()
        ]
    )[:7]
    assert np.all(np.abs(tau_g[arm_v]) <= 0.3 * effort)


@pytest.mark.parametrize("pose", UPRIGHT_POSES[1::3], ids=lambda p: "x{}_y{}".format(*p[:2]))
def test_frontal_pre_grasp_is_reachable_from_ready(world, pose):
    """The hand 12 cm in front of the upright book's centre, palm facing its spine."""
    X_WB = _book_pose(*pose)
    R_BG = RotationMatrix(RollPitchYaw(np.deg2rad([90.0, -90.0, 90.0])))
    X_WG = X_WB @ RigidTransform(R_BG, [-0.12, 0.0, 0.0])
    q = solve_arm_ik(world.scene, X_WG=X_WG, q_arm_guess=READY_Q_ARM)
    world.set(q)
    X = world.scene.hand_frame.CalcPoseInWorld(world.plant_context)
    np.testing.assert_allclose(X.translation(), X_WG.translation(), atol=2e-6)
