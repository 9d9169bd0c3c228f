"""The cost of one predicted robot state: collisions with the environment and joint limits."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    CollisionFilterDeclaration,
    Cylinder,
    Ellipsoid,
    GeometrySet,
    Role,
    SceneGraph,
    Sphere,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    Joint,
    ModelInstanceIndex,
    RevoluteJoint,
    RigidBody,
    WeldJoint,
)
from pydrake.systems.framework import Context


@dataclass
class StepCost:
    """The cost terms of one predicted state, each in [0, 1], and the distance they came
    from."""

    collision: float
    joint_limit: float
    min_distance: float  # the smallest robot-environment signed distance within the margin, m
    # (inf when no pair is that close)
    nearest: float = np.inf  # the smallest distance the query looked at (see Evaluate)

    @property
    def total(self) -> float:
        return max(self.collision, self.joint_limit)


def _bounding_radius(shape) -> float | None:
    """The radius of a sphere about the shape's origin that holds it, or None for a shape
    this does not know."""
    if isinstance(shape, Sphere):
        return shape.radius()
    if isinstance(shape, Box):
        return 0.5 * float(np.linalg.norm([shape.width(), shape.depth(), shape.height()]))
    if isinstance(shape, Cylinder):
        return float(np.hypot(shape.radius(), 0.5 * shape.length()))
    if isinstance(shape, Capsule):
        return shape.radius() + 0.5 * shape.length()
    if isinstance(shape, Ellipsoid):
        return max(shape.a(), shape.b(), shape.c())
    return None


class MotionBound:
    """An upper bound on how far any point of the robot's proximity geometry moves when its
    joint positions go from q_0 to q:

        delta(q, q_0) = sum_j R_j |q_j - q_0,j|,

    over the robot's revolute joints, with R_j the largest distance from joint j's axis
    origin to any point of the geometry it moves, in any configuration. A rotation by dq
    about an axis moves a point at distance r from it along an arc of length r |dq|, and
    the motions of the joints add up, so every point moves at most delta. R_j is found from
    the tree's fixed offsets: R(B) = max(|o_B - c_G| + rho_G over B's geometries G,
    |o_B - o_C| + R(C) over the bodies C that B carries), with o_B the origin of the joint
    that carries B and rho_G the radius of a sphere about G's origin that holds G.

    :meth:`Make` returns None where that does not hold: a robot joint that is neither
    revolute nor welded, or a shape whose bounding sphere it does not know.
    """

    def __init__(self, position_index: np.ndarray, radii: np.ndarray):
        self._index = position_index
        self._radii = radii

    @staticmethod
    def Make(plant: MultibodyPlant, scene_graph: SceneGraph,
             robot_models: Iterable[ModelInstanceIndex]) -> MotionBound | None:
        robot_models = {int(m) for m in robot_models}
        inspector = scene_graph.model_inspector()
        context = plant.CreateDefaultContext()
        inboard = {}  # body index -> the joint that carries it
        for index in plant.GetJointIndices():
            joint = plant.get_joint(index)
            if int(joint.child_body().model_instance()) in robot_models:
                if not isinstance(joint, (RevoluteJoint, WeldJoint)):
                    return None
                inboard[int(joint.child_body().index())] = joint
        origin = {b: joint.frame_on_child().CalcPoseInWorld(context).translation()
                  for b, joint in inboard.items()}
        children: dict[int, list[int]] = {}
        for b, joint in inboard.items():
            children.setdefault(int(joint.parent_body().index()), []).append(b)
        radius: dict[int, float] = {}

        def reach(b: int) -> float | None:
            """R(B) about o_B, or None for a shape without a bounding radius."""
            body = plant.get_body(BodyIndex(b))
            X_WB = body.body_frame().CalcPoseInWorld(context)
            r = 0.0
            frame_id = plant.GetBodyFrameIdIfExists(body.index())
            for g in inspector.GetGeometries(frame_id, Role.kProximity) if frame_id else []:
                rho = _bounding_radius(inspector.GetShape(g))
                if rho is None:
                    return None
                c = (X_WB @ inspector.GetPoseInFrame(g)).translation()
                r = max(r, float(np.linalg.norm(c - origin[b])) + rho)
            for c in children.get(b, []):
                rc = reach(c)
                if rc is None:
                    return None
                r = max(r, float(np.linalg.norm(origin[c] - origin[b])) + rc)
            radius[b] = r
            return r

        positions, radii = [], []
        for b, joint in inboard.items():
            if isinstance(joint, RevoluteJoint):
                r = reach(b)
                if r is None:
                    return None
                positions.append(joint.position_start())
                radii.append(r)
        return MotionBound(np.array(positions, dtype=int), np.array(radii))

    def __call__(self, q: np.ndarray, q0: np.ndarray) -> float:
        index = self._index
        return float(self._radii @ np.abs(q[index] - q0[index]))


class PredictionCost:
    """Collision and joint-limit cost of a robot state, on a SceneGraph's context.

    **Which geometry pairs.** Robot geometry (every proximity geometry of the bodies of
    ``robot_models``) against the environment (every other proximity geometry), except the
    ``grasped_bodies``: the object of the grasp must be touched, so touching it is no cost.
    The robot's own pairs and the environment's own pairs are no cost either, nor are the
    pairs of ``allowed_contacts`` (robot model, environment model): the hand on the table
    that the object is taken from, where a flat book is grasped with the fingertips on the
    table top and Slide-and-Grasp slides it along. The selection
    is applied as collision filters to the given context (``ApplyFilters``): the signed
    distance query's broadphase then never visits the other pairs, and pairs farther apart
    than the margin are culled there too.

    **Collision term.** c_col = clip((m - d_min) / m, 0, 1), with d_min the smallest signed
    distance over those pairs and m = ``collision_margin``: 0 beyond the margin, growing
    linearly as the robot approaches, 1 on contact or penetration (d <= 0).

    **Joint-limit term.** For each joint of ``limit_joints`` with finite limits,
    s_j = clip(1 - e_j / m_l, 0, 1), with e_j the distance to the nearer limit and
    m_l = ``joint_limit_margin``; c_lim = max_j s_j: 0 outside the zone of width m_l inside
    the limits, 1 at a limit (or beyond).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        scene_graph: SceneGraph,
        *,
        robot_models: Iterable[ModelInstanceIndex],
        grasped_bodies: Iterable[RigidBody],
        limit_joints: Iterable[Joint],
        collision_margin: float,
        joint_limit_margin: float,
        allowed_contacts: Iterable[tuple[ModelInstanceIndex, ModelInstanceIndex]] = (),
    ):
        if not collision_margin > 0 or not joint_limit_margin > 0:
            raise ValueError(
                f"PredictionCost: expected margins > 0, got collision_margin="
                f"{collision_margin!r}, joint_limit_margin={joint_limit_margin!r}"
            )
        self._plant = plant
        self._scene_graph = scene_graph
        self._margin = float(collision_margin)
        self._limit_margin = float(joint_limit_margin)
        robot_models = {int(m) for m in robot_models}
        grasped = {int(b.index()) for b in grasped_bodies}
        inspector = scene_graph.model_inspector()
        robot, environment, ignored = [], [], []
        by_model: dict[int, list] = {}
        for geometry_id in inspector.GetAllGeometryIds(Role.kProximity):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
            if body is None:
                environment.append(geometry_id)  # registered by another source: the world
                continue
            by_model.setdefault(int(body.model_instance()), []).append(geometry_id)
            if int(body.index()) in grasped:
                ignored.append(geometry_id)
            elif int(body.model_instance()) in robot_models:
                robot.append(geometry_id)
            else:
                environment.append(geometry_id)
        self._allowed = [
            (GeometrySet(by_model.get(int(a), [])), GeometrySet(by_model.get(int(b), [])))
            for a, b in allowed_contacts
        ]
        if not robot:
            raise ValueError("PredictionCost: the robot models have no proximity geometry")
        self._robot = GeometrySet(robot)
        self._others = GeometrySet(environment + ignored)
        self._ignored = GeometrySet(ignored)
        self._num_environment = len(environment)
        joints = [j for j in limit_joints if j.num_positions() == 1]
        lower = np.array([j.position_lower_limits()[0] for j in joints])
        upper = np.array([j.position_upper_limits()[0] for j in joints])
        finite = np.isfinite(lower) & np.isfinite(upper)
        self._limit_q = np.array([j.position_start() for j in joints], dtype=int)[finite]
        self._lower, self._upper = lower[finite], upper[finite]

    @property
    def collision_margin(self) -> float:
        return self._margin

    def ApplyFilters(self, scene_graph_context: Context) -> None:
        """Restricts the context's proximity queries (and a plant's contact on it) to the
        robot-environment pairs: filters the robot's own pairs, the environment's own pairs,
        every pair with a grasped body and the allowed contacts."""
        declaration = (
            CollisionFilterDeclaration()
            .ExcludeWithin(self._robot)
            .ExcludeWithin(self._others)
            .ExcludeBetween(self._robot, self._ignored)
        )
        for a, b in self._allowed:
            declaration.ExcludeBetween(a, b)
        self._scene_graph.collision_filter_manager(scene_graph_context).Apply(declaration)

    def Evaluate(self, query_object, q: np.ndarray, *, clearance: float = 0.0) -> StepCost:
        """The cost of configuration ``q`` (the plant's positions), whose geometry poses the
        ``query_object`` holds (of a context on which :meth:`ApplyFilters` was called).

        With ``clearance`` > 0 the query looks that much beyond the margin, and the result's
        ``nearest`` is the smallest distance found within margin + clearance (inf if none):
        what :meth:`EvaluateFree` needs to know when no pair can be within the margin."""
        d_min = np.inf
        if self._num_environment:
            for pair in query_object.ComputeSignedDistancePairwiseClosestPoints(
                max_distance=self._margin + clearance
            ):
                d_min = min(d_min, pair.distance)
        collision = float(np.clip((self._margin - d_min) / self._margin, 0.0, 1.0))
        return StepCost(collision=collision, joint_limit=self._joint_limit(q),
                        min_distance=float(d_min) if d_min <= self._margin else np.inf,
                        nearest=float(d_min))

    def EvaluateFree(self, q: np.ndarray) -> StepCost:
        """The cost of configuration ``q`` known to have no robot-environment pair within the
        margin (no distance query): its joint-limit term only."""
        return StepCost(collision=0.0, joint_limit=self._joint_limit(q), min_distance=np.inf)

    def _joint_limit(self, q: np.ndarray) -> float:
        if not self._limit_q.size:
            return 0.0
        qj = q[self._limit_q]
        e = np.minimum(qj - self._lower, self._upper - qj)
        return float(np.clip(1.0 - e / self._limit_margin, 0.0, 1.0).max())


__all__ = ["MotionBound", "PredictionCost", "StepCost"]
