"""Task coordinates y = s(x) on which movement primitives live (paper Section II).

A task coordinate selects the part y of the full state that an MP acts on, for instance the
hand position in the object's frame ("XYZ Hand-Object" of paper Fig. 3). Each one provides,
for a MultibodyPlant and a context of that plant,

- ``y`` (``num_y``): the coordinate itself,
- ``J`` (``num_ydot`` x ``plant.num_velocities()``): the task Jacobian, ydot = J v,
- ``Jdot v`` (``num_ydot``): the bias acceleration, ydotdot = J vdot + Jdot v,

which is what the task-space inverse dynamics (paper Eq. 2) needs. The classes hold no state
and no Context of their own. :class:`TaskKinematics` evaluates every coordinate of a
hierarchy once per plant state: the plant gives the pose, spatial velocity Jacobian and bias
acceleration of each frame that moves (a few calls per frame), and one compiled kernel
(:mod:`drake_hds.primitives.kinematics_kernels`) computes every coordinate from them. A
coordinate's own ``CalcY``, ``CalcJacobian``, ``CalcBias`` and ``CalcAll`` run the same kernel
for it alone. :class:`TaskCoordinateSystem` wraps one coordinate as a LeafSystem with outputs
``y``, ``ydot`` and ``task_state``.

Jacobians are taken with respect to the plant's generalized velocities v (not qdot), over all
velocities of the plant, including those of free objects: a coordinate relative to the book
moves when the book moves.

Long because the coordinates, :class:`CoordinateEvaluator` (every coordinate in one
kernel call) and :class:`TaskKinematics` share the coordinates' private row layout
(``_Row``), which is what lets every coordinate be evaluated once per plant state; split,
the evaluator would import another module's private layout.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, Joint, RigidBody
from pydrake.systems.framework import BasicVector, Context, LeafSystem

import drake_hds.primitives.kinematics_kernels as kk
from drake_hds.errors import SimulationDivergedError
from drake_hds.instrument import callback

_kV = JacobianWrtVariable.kV


def _check_name(where: str, name) -> str:
    if not isinstance(name, str) or not name:
        raise ValueError(f"{where}.name: expected a non-empty string, got {name!r}")
    return name


def _check_frame(where: str, key: str, plant: MultibodyPlant, frame) -> Frame:
    if not isinstance(frame, Frame):
        raise ValueError(f"{where}.{key}: expected a pydrake Frame, got {frame!r}")
    if frame.GetParentPlant() is not plant:
        raise ValueError(f"{where}.{key}: frame '{frame.name()}' does not belong to the plant")
    return frame


def _check_plant(where: str, plant) -> MultibodyPlant:
    if not isinstance(plant, MultibodyPlant):
        raise ValueError(f"{where}.plant: expected a MultibodyPlant, got {plant!r}")
    if not plant.is_finalized():
        raise ValueError(f"{where}.plant: expected a finalized MultibodyPlant")
    return plant


def _check_point(where: str, key: str, p) -> np.ndarray:
    p = np.asarray(p, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{where}.{key}: expected 3 finite numbers, got {p!r}")
    return p


@dataclass
class _Row:
    """A coordinate's row of the kernel's table (see kinematics_kernels)."""

    kind: int
    frames: tuple = ()  # (B, A) or (B, A, F) Frames; () for joints
    axes: int = kk.HEADING
    on_top: bool = False
    p_BQ: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    joints: tuple = ((), ())  # q and v indices
    surface_height: float = 0.0  # LOWEST_POINT


class TaskCoordinate(abc.ABC):
    """A task coordinate y with its Jacobian J (ydot = J v) and bias Jdot v.

    Attributes:
        name: a unique name (the controller and the MPs address the task by it).
        num_y: size of y.
        num_ydot: size of the task velocity ydot (equal to num_y, except for orientations).
    """

    name: str
    num_y: int
    num_ydot: int

    def _row(self) -> _Row | None:
        """This coordinate's row of the compiled table, or None for a coordinate that
        overrides CalcY, CalcJacobian and CalcBias itself."""
        return None

    def _evaluator(self, plant) -> CoordinateEvaluator:
        evaluator = getattr(self, "_own_evaluator", None)
        if evaluator is None or evaluator.plant is not plant:
            evaluator = CoordinateEvaluator(plant, [self])
            self._own_evaluator = evaluator
        return evaluator

    def CalcAll(
        self, plant: MultibodyPlant, plant_context: Context
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, J, Jdot v) in one call."""
        states, J, bias = self._evaluator(plant).Evaluate(plant_context)
        return states[: self.num_y].copy(), J.copy(), bias.copy()

    def CalcY(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns y, shape (num_y,)."""
        return self.CalcAll(plant, plant_context)[0]

    def CalcJacobian(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns J, shape (num_ydot, plant.num_velocities()), with ydot = J v."""
        return self.CalcAll(plant, plant_context)[1]

    def CalcBias(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns Jdot v, shape (num_ydot,): the task acceleration when vdot = 0."""
        return self.CalcAll(plant, plant_context)[2]

    def CalcYdot(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns ydot = J v, shape (num_ydot,)."""
        return self.CalcJacobian(plant, plant_context) @ plant.GetVelocities(plant_context)

    def EquivalenceKey(self):
        """A hashable value that two coordinates share only if they always give the same y, J
        and Jdot v (same class, plant, frames and points), or None: never shared.

        A consumer of several coordinates (the task kinematics) evaluates equivalent ones
        once. Each class here returns a key for its own exact type only, so that a subclass
        with further parameters is never taken for its base.
        """
        return None


def _frame_key(frame: Frame | None):
    return None if frame is None else int(frame.index())


class RelativePosition(TaskCoordinate):
    """Position of a point Q of frame B measured and expressed in frame A: y = p_AQ_A (3,).

    With A the object's (book's) body frame and B the hand frame this is the paper's
    "XYZ Hand-Object" coordinate p_OH_O. ydot = v_AQ_A is Q's velocity in A (the time
    derivative of the components of p_AQ in A), so num_ydot = num_y = 3. Units: m, m/s.
    Jdot v is Q's acceleration measured in A at vdot = 0, with the terms of A's rotation
    (MultibodyPlant's CalcBiasTranslationalAcceleration(B, p_BQ, A, A)).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        name: str,
        frame_A: Frame,
        frame_B: Frame,
        p_BQ_B: Sequence[float] = (0.0, 0.0, 0.0),
    ):
        where = "RelativePosition"
        self.name = _check_name(where, name)
        self._plant = _check_plant(where, plant)
        self._frame_A = _check_frame(where, "frame_A", plant, frame_A)
        self._frame_B = _check_frame(where, "frame_B", plant, frame_B)
        self._p_BQ_B = _check_point(where, "p_BQ_B", p_BQ_B)
        self.num_y = 3
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not RelativePosition:
            return None
        return (RelativePosition, id(self._plant), _frame_key(self._frame_A),
                _frame_key(self._frame_B), tuple(self._p_BQ_B.tolist()))

    def _row(self):
        return _Row(kk.RELATIVE_POSITION, (self._frame_B, self._frame_A), p_BQ=self._p_BQ_B)


class RelativeOrientation(TaskCoordinate):
    """Orientation of frame B relative to frame A, as the unit quaternion of R_AB.

    y = (w, x, y, z) of R_AB (num_y = 4), with the sign chosen so that w >= 0 (y is continuous
    except where the relative rotation passes through a half turn, w = 0). The task velocity
    is the relative angular velocity w_AB_A, B's angular velocity in A expressed in A
    (num_ydot = 3, rad/s); it is not d/dt y. With A the object frame and B the hand frame this
    is the hand orientation relative to the object. :meth:`RotationError` gives the
    rotation vector from y to a goal orientation, for attractor dynamics on this coordinate.
    """

    def __init__(self, plant: MultibodyPlant, *, name: str, frame_A: Frame, frame_B: Frame):
        where = "RelativeOrientation"
        self.name = _check_name(where, name)
        self._plant = _check_plant(where, plant)
        self._frame_A = _check_frame(where, "frame_A", plant, frame_A)
        self._frame_B = _check_frame(where, "frame_B", plant, frame_B)
        self._R_RA = np.eye(3)
        self.num_y = 4
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not RelativeOrientation:
            return None
        return (RelativeOrientation, id(self._plant), _frame_key(self._frame_A),
                _frame_key(self._frame_B))

    def _row(self):
        return _Row(kk.RELATIVE_ORIENTATION, (self._frame_B, self._frame_A),
                    rotation=self._R_RA)

    @staticmethod
    def RotationError(y: Sequence[float], y_goal: Sequence[float]) -> np.ndarray:
        """Rotation vector (3,) of R_AG R_AB^T, expressed in A: the axis times the angle (rad)
        by which B must turn, measured in A, to reach the goal orientation G.

        An attractor ydot = K * RotationError(y, y_goal) turns B towards G. Both arguments are
        quaternions (w, x, y, z) of R_AB and R_AG; they need not be normalised.
        """
        R_AB = RotationMatrix(Quaternion(np.asarray(y, dtype=float) / np.linalg.norm(y)))
        R_AG = RotationMatrix(Quaternion(np.asarray(y_goal, dtype=float) / np.linalg.norm(y_goal)))
        aa = (R_AG @ R_AB.inverse()).ToAngleAxis()
        return aa.angle() * aa.axis()


class OrientationInReference(RelativeOrientation):
    """A :class:`RelativeOrientation` of frame B measured in a reference frame R fixed to A.

    y = quaternion (w, x, y, z) of R_RB = R_RA R_AB with w >= 0 (4), ydot = w_AB_R = R_RA w_AB_A
    (3), J = R_RA J_A and Jdot v = R_RA (Jdot v)_A, since R_RA is constant. Choose R at (or
    near) the orientation an attractor aims for: the quaternion changes sign where R_RB passes
    a half turn, which must not happen near the goal.
    """

    def __init__(self, plant, *, name: str, frame_A: Frame, frame_B: Frame, R_AR: RotationMatrix):
        super().__init__(plant, name=name, frame_A=frame_A, frame_B=frame_B)
        self._R_RA = R_AR.inverse().matrix()

    def EquivalenceKey(self):
        if type(self) is not OrientationInReference:
            return None
        return (OrientationInReference, id(self._plant), _frame_key(self._frame_A),
                _frame_key(self._frame_B), tuple(np.round(self._R_RA, 12).ravel()))


#: ``axes="heading"`` uses A's y axis where A's x axis is this close to the vertical [deg].
HEADING_FALLBACK_DEG = 10.0
_HEADING_FALLBACK_RHO2 = math.sin(math.radians(HEADING_FALLBACK_DEG)) ** 2
_AXES = {"heading": kk.HEADING, "across": kk.ACROSS, "world": kk.WORLD}


class _HeadingFrame:
    """The heading frame Ah of an object frame A, and where it is anchored.

    Ah's z axis is the world's up and its x axis the horizontal direction x_W of one of A's
    axes (the heading psi = atan2(x_W[1], x_W[0])), so that an object that tips over, or lies
    on either face, keeps the same "above", "in front of" and "beside":

    - ``axes="heading"``: x_W = R_WA e_x, A's x axis;
    - ``axes="across"``: x_W = +-R_WA e_i across the object's narrowest horizontal extent:
      of A's two axes nearest the horizontal, the one along which the points P (the corners
      of the object's box) span less, its sign such that y = e_z x x_W points towards the
      origin of the frame ``facing`` (the robot's base, say). A grasp that closes along x
      takes the object across its thickness when it stands and across its width when it
      lies flat, and a hand tilted about x leans towards the robot either way;
    - ``axes="world"``: the world's axes.

    Its origin O is A's origin, or (``origin_on_top``) A's origin raised to the height of the
    highest of the points P (the centre of the object's top, whichever face is up).

    J_WO is exact; it switches where two points are equally high. J_psi (1 x nv) is exact;
    the choice of axis and sign switches where the extents or the directions tie. With
    ``axes="heading"``, where A's x axis is within HEADING_FALLBACK_DEG of the vertical (the
    object stands on the face its x axis points through, e.g. a book on its spine) its
    heading is undefined, and psi is that of A's y axis less 90 deg instead (the same psi
    where both are defined and x is horizontal; a jump where the rule switches, as any choice
    of a heading for every orientation must have somewhere).
    """

    def __init__(self, frame_A: Frame, axes: str, p_AP_A, frame_F: Frame | None = None,
                 origin_on_top: bool = True):
        if axes not in _AXES:
            raise ValueError(f"axes: expected 'heading', 'across' or 'world', got {axes!r}")
        p = np.asarray(p_AP_A, dtype=float).reshape(-1, 3)
        if p.shape[0] == 0 or not np.all(np.isfinite(p)):
            raise ValueError(f"p_AP_A: expected a non-empty list of 3-vectors, got {p_AP_A!r}")
        if p.shape[0] > kk.MAX_POINTS:
            raise ValueError(f"p_AP_A: expected at most {kk.MAX_POINTS} points, got {len(p)}")
        if axes == "across" and (frame_F is None or p.shape[0] < 2):
            raise ValueError("axes: 'across' needs the object's box corners and a frame facing")
        self.frame_A = frame_A
        self.axes = axes
        self.p_AP_A = p
        self.frame_F = frame_F
        self.origin_on_top = bool(origin_on_top)
        self.key = (int(frame_A.index()), axes, _frame_key(frame_F), self.origin_on_top,
                    tuple(np.round(p, 12).ravel()))

    def row(self, kind: int, frame_B: Frame, **kwargs) -> _Row:
        frames = (frame_B, self.frame_A) + ((self.frame_F,) if self.frame_F is not None else ())
        return _Row(kind, frames, axes=_AXES[self.axes], on_top=self.origin_on_top,
                    points=self.p_AP_A, **kwargs)


class PositionInHeadingFrame(TaskCoordinate):
    """Position of a point Q of frame B relative to an object frame A, in A's heading frame.

    y = R_AhW (p_WQ - p_WO) (3, m), with the heading frame Ah and the anchor O of
    :class:`_HeadingFrame`: the hand's position "in front of", "beside" and "above" the
    object, which keeps its meaning when the object tips over or turns.

    ydot = R_AhW (v_WQ - v_WO) - psidot (e_z x y), so J = R_AhW (J_WQ - J_WO) - (e_z x y) J_psi.
    Jdot v is R_AhW (Jdot v)_WQ: exact while the object is at rest, the controller's case
    (the robot's columns of J are what it uses); the terms in the object's own velocity are
    left out.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        name: str,
        frame_A: Frame,
        frame_B: Frame,
        p_BQ_B: Sequence[float] = (0.0, 0.0, 0.0),
        axes: str = "heading",
        p_AP_A: Sequence[Sequence[float]] = ((0.0, 0.0, 0.0),),
        frame_F: Frame | None = None,
        origin_on_top: bool = True,
    ):
        where = "PositionInHeadingFrame"
        self.name = _check_name(where, name)
        self._plant = _check_plant(where, plant)
        _check_frame(where, "frame_A", plant, frame_A)
        self._frame_B = _check_frame(where, "frame_B", plant, frame_B)
        if frame_F is not None:
            _check_frame(where, "frame_F", plant, frame_F)
        self._p_BQ_B = _check_point(where, "p_BQ_B", p_BQ_B)
        try:
            self._heading = _HeadingFrame(frame_A, axes, p_AP_A, frame_F, origin_on_top)
        except ValueError as e:
            raise ValueError(f"{where}.{e}") from None
        self.num_y = 3
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not PositionInHeadingFrame:
            return None
        return (PositionInHeadingFrame, id(self._plant), self._heading.key,
                _frame_key(self._frame_B), tuple(self._p_BQ_B.tolist()))

    def _row(self):
        return self._heading.row(kk.HEADING_POSITION, self._frame_B, p_BQ=self._p_BQ_B)


class OrientationInHeadingFrame(TaskCoordinate):
    """Orientation of frame B in a reference frame R fixed to the heading frame Ah of an object
    frame A (``axes`` "heading" or "across", see :class:`_HeadingFrame`): y = quaternion
    (w, x, y, z) of R_RB with w >= 0.

    R_RB = R_RAh R_AhW R_WB with R_AhR = ``R_AhR`` (constant). The task velocity is B's angular
    velocity relative to Ah, in R: ydot = R_RAh R_AhW (w_WB - psidot e_z), so J = R_RAh
    (R_AhW Jw_WB - e_z J_psi); Jdot v is R_RAh R_AhW (Jdot v)_WB (exact while the object is at
    rest, as for :class:`PositionInHeadingFrame`).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        name: str,
        frame_A: Frame,
        frame_B: Frame,
        R_AhR: RotationMatrix,
        axes: str = "heading",
        p_AP_A: Sequence[Sequence[float]] = ((0.0, 0.0, 0.0),),
        frame_F: Frame | None = None,
    ):
        where = "OrientationInHeadingFrame"
        self.name = _check_name(where, name)
        self._plant = _check_plant(where, plant)
        _check_frame(where, "frame_A", plant, frame_A)
        self._frame_B = _check_frame(where, "frame_B", plant, frame_B)
        if frame_F is not None:
            _check_frame(where, "frame_F", plant, frame_F)
        if axes == "world":
            raise ValueError(f"{where}.axes: expected 'heading' or 'across', got 'world'")
        try:
            self._heading = _HeadingFrame(frame_A, axes, p_AP_A, frame_F, False)
        except ValueError as e:
            raise ValueError(f"{where}.{e}") from None
        self._R_RAh = R_AhR.inverse().matrix()
        self.num_y = 4
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not OrientationInHeadingFrame:
            return None
        return (OrientationInHeadingFrame, id(self._plant), self._heading.key,
                _frame_key(self._frame_B), tuple(np.round(self._R_RAh, 12).ravel()))

    def _row(self):
        return self._heading.row(kk.HEADING_ORIENTATION, self._frame_B, rotation=self._R_RAh)


class JointPositions(TaskCoordinate):
    """Positions of a list of single-DoF joints: y = (q_j1, ..., q_jn), ydot = (v_j1, ...).

    For finger flexion and spread angles (rad) or prismatic joints (m). J selects the joints'
    velocities and the bias Jdot v is zero.
    """

    def __init__(self, plant: MultibodyPlant, *, name: str, joints: Sequence[Joint]):
        where = "JointPositions"
        self.name = _check_name(where, name)
        self._plant = _check_plant(where, plant)
        joints = list(joints)
        if not joints:
            raise ValueError(f"{where}.joints: expected at least one joint, got none")
        if len(joints) > kk.MAX_JOINTS:
            raise ValueError(f"{where}.joints: expected at most {kk.MAX_JOINTS} joints, "
                             f"got {len(joints)}")
        q_index, v_index = [], []
        for joint in joints:
            if not isinstance(joint, Joint) or joint.GetParentPlant() is not plant:
                raise ValueError(f"{where}.joints: expected joints of the plant, got {joint!r}")
            if joint.num_positions() != 1 or joint.num_velocities() != 1:
                raise ValueError(
                    f"{where}.joints: expected single-DoF joints, joint '{joint.name()}' has "
                    f"{joint.num_positions()} positions and {joint.num_velocities()} velocities"
                )
            q_index.append(joint.position_start())
            v_index.append(joint.velocity_start())
        if len(set(v_index)) != len(v_index):
            raise ValueError(f"{where}.joints: expected distinct joints, got a repeated joint")
        self.joints = tuple(joints)
        self.velocity_indices = np.array(v_index, dtype=int)
        self._q_index = np.array(q_index, dtype=int)
        self.num_y = len(joints)
        self.num_ydot = len(joints)

    def EquivalenceKey(self):
        if type(self) is not JointPositions:
            return None
        return (JointPositions, id(self._plant), tuple(self.velocity_indices.tolist()))

    def _row(self):
        return _Row(kk.JOINT_POSITIONS, joints=(tuple(self._q_index.tolist()),
                                                tuple(self.velocity_indices.tolist())))


class HeightAboveTable(TaskCoordinate):
    """Height of the lowest of a set of points Q_i of a body above the table top (1,), m.

    y = min_i (p_WQi)_z - table_top_height. With the eight corners of the book's box, y is the
    height of the book's lowest point: 0 while it stands or lies on the table, > 0 once lifted.
    With a single point (for instance the body origin) it is that point's height. J and
    Jdot v are those of the point that is currently lowest (the lowest index among ties): y
    is continuous, but its Jacobian switches where two points are equally low.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        name: str,
        body: RigidBody,
        table_top_height: float,
        p_BQ_B: Sequence[Sequence[float]] = ((0.0, 0.0, 0.0),),
    ):
        where = "HeightAboveTable"
        self.name = _check_name(where, name)
        self._plant = _check_plant(where, plant)
        if not isinstance(body, RigidBody) or body.GetParentPlant() is not plant:
            raise ValueError(f"{where}.body: expected a body of the plant, got {body!r}")
        h = float(table_top_height)
        if not np.isfinite(h):
            raise ValueError(f"{where}.table_top_height: expected a finite number, got {h!r}")
        p = np.asarray(p_BQ_B, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0 or not np.all(np.isfinite(p)):
            raise ValueError(
                f"{where}.p_BQ_B: expected a non-empty list of 3-vectors of finite numbers, "
                f"got {p_BQ_B!r}"
            )
        if p.shape[0] > kk.MAX_POINTS:
            raise ValueError(f"{where}.p_BQ_B: expected at most {kk.MAX_POINTS} points, "
                             f"got {p.shape[0]}")
        self._frame_B = body.body_frame()
        self._p_BQ_B = p
        self._table_top_height = h
        self.num_y = 1
        self.num_ydot = 1

    def EquivalenceKey(self):
        if type(self) is not HeightAboveTable:
            return None
        return (
            HeightAboveTable,
            id(self._plant),
            int(self._frame_B.index()),
            self._table_top_height,
            tuple(self._p_BQ_B.ravel().tolist()),
        )

    def _row(self):
        return _Row(kk.LOWEST_POINT, (self._frame_B, self._frame_B), points=self._p_BQ_B,
                    surface_height=self._table_top_height)


class HeightAboveSurface(TaskCoordinate):
    """Height of a point Q of frame B above the plane z = 0 of a surface frame S: y = (p_SQ_S)_z
    (1, m); for instance the hand's grasp centre above the table top. ydot, J and Jdot v are
    the z components of :class:`RelativePosition`'s."""

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        name: str,
        frame_S: Frame,
        frame_B: Frame,
        p_BQ_B: Sequence[float] = (0.0, 0.0, 0.0),
    ):
        self._position = RelativePosition(
            plant, name=name, frame_A=frame_S, frame_B=frame_B, p_BQ_B=p_BQ_B
        )
        self.name = name
        self.num_y = 1
        self.num_ydot = 1

    def EquivalenceKey(self):
        if type(self) is not HeightAboveSurface:
            return None
        return (HeightAboveSurface, self._position.EquivalenceKey())

    def _row(self):
        row = self._position._row()
        row.kind = kk.HEIGHT
        return row


class CoordinateEvaluator:
    """Every coordinate of a list on one plant, in one kernel call (what TaskKinematics and
    the controller's own task evaluation run).

    The frames that the coordinates name are gathered once; those of anchored bodies (the
    table, the robot's base) have a constant pose and no velocity, the others are read from
    the plant at each evaluation: pose, spatial velocity Jacobian and bias acceleration.
    """

    def __init__(self, plant: MultibodyPlant, coordinates: Sequence[TaskCoordinate]):
        self.plant = plant
        nv = plant.num_velocities()
        rows = []
        for coordinate in coordinates:
            row = coordinate._row()
            if row is None:
                raise ValueError(
                    f"TaskKinematics.coordinates: {type(coordinate).__name__} "
                    f"'{coordinate.name}' is not evaluated by the task kinematics")
            rows.append(row)
        frames: dict[int, Frame] = {}
        for row in rows:
            for frame in row.frames:
                frames.setdefault(int(frame.index()), frame)
        self._frames = list(frames.values())
        position = {key: i for i, key in enumerate(frames)}
        K = len(self._frames)
        self._R = np.zeros((max(K, 1), 3, 3))
        self._p = np.zeros((max(K, 1), 3))
        self._J = np.zeros((max(K, 1), 6, nv))
        self._b = np.zeros((max(K, 1), 6))
        context = plant.CreateDefaultContext()
        world = plant.world_frame()
        self._moving = []
        for i, frame in enumerate(self._frames):
            if plant.IsAnchored(frame.body()):
                X = frame.CalcPoseInWorld(context)
                self._R[i], self._p[i] = X.rotation().matrix(), X.translation()
            else:
                self._moving.append((i, frame))
        self._world = world
        C = len(rows)
        self._kinds = np.array([row.kind for row in rows], dtype=np.int64)
        self._ints = np.zeros((C, kk.NUM_INTS), dtype=np.int64)
        self._floats = np.zeros((C, kk.NUM_FLOATS))
        self._points = np.zeros((C, kk.MAX_POINTS, 3))
        self._joints = np.zeros((C, 2, kk.MAX_JOINTS), dtype=np.int64)
        self.state_sizes = [c.num_y + c.num_ydot for c in coordinates]
        self.row_sizes = [c.num_ydot for c in coordinates]
        state_start = row_start = 0
        for c, row in enumerate(rows):
            ints = self._ints[c]
            ints[kk.B:kk.F + 1] = -1
            for slot, frame in zip((kk.B, kk.A, kk.F), row.frames, strict=False):
                ints[slot] = position[int(frame.index())]
            ints[kk.AXES] = row.axes
            ints[kk.ON_TOP] = int(row.on_top)
            ints[kk.NUM_POINTS] = len(row.points)
            ints[kk.NUM_JOINTS] = len(row.joints[0])
            ints[kk.STATE], ints[kk.ROW] = state_start, row_start
            floats = self._floats[c]
            floats[kk.P_BQ:kk.P_BQ + 3] = row.p_BQ
            floats[kk.ROTATION:kk.ROTATION + 9] = np.asarray(row.rotation).ravel()
            if len(row.points):
                floats[kk.EXTENT:kk.EXTENT + 3] = np.ptp(row.points, axis=0)
                self._points[c, : len(row.points)] = row.points
            floats[kk.FALLBACK] = (row.surface_height if row.kind == kk.LOWEST_POINT
                                   else _HEADING_FALLBACK_RHO2)
            for i, (iq, iv) in enumerate(zip(*row.joints, strict=True)):
                self._joints[c, 0, i], self._joints[c, 1, i] = iq, iv
            state_start += self.state_sizes[c]
            row_start += self.row_sizes[c]
        self.states = np.zeros(state_start)
        self.J = np.zeros((row_start, nv))
        self.bias = np.zeros(row_start)
        self._zero = np.zeros(3)

    def Evaluate(self, plant_context: Context):
        """(task states, J, Jdot v) at the plant state in ``plant_context``: arrays of this
        evaluator, overwritten by the next call."""
        plant, world, zero = self.plant, self._world, self._zero
        for i, frame in self._moving:
            X = frame.CalcPoseInWorld(plant_context).GetAsMatrix34()
            self._R[i] = X[:, :3]
            self._p[i] = X[:, 3]
            self._J[i] = plant.CalcJacobianSpatialVelocity(
                plant_context, _kV, frame, zero, world, world)
            self._b[i] = plant.CalcBiasSpatialAcceleration(
                plant_context, _kV, frame, zero, world, world).get_coeffs()
        kk.evaluate(self._kinds, self._ints, self._floats, self._points, self._joints,
                    self._R, self._p, self._J, self._b, plant.GetPositions(plant_context),
                    plant.GetVelocities(plant_context), self.states, self.J, self.bias)
        return self.states, self.J, self.bias


class TaskCoordinateSystem(LeafSystem):
    """Evaluates one :class:`TaskCoordinate` on the plant state: outputs y, ydot = J v and
    [y; ydot].

    .. pydrake_system::

        name: TaskCoordinateSystem
        input_ports:
        - plant_state
        output_ports:
        - y
        - ydot
        - task_state

    ``plant_state`` is the plant's full state [q; v] (size nq + nv), for instance the plant's
    ``state`` output port. ``y`` has size num_y and ``ydot`` size num_ydot; ``task_state`` is
    [y; ydot] (num_y + num_ydot), what a movement primitive's ``task_state`` input takes
    (:func:`connect_task_state`). All three depend on the input only (no state of their own,
    not the time), so an MP wired to them forms no algebraic loop with a discrete plant. The
    system evaluates the coordinate on a scratch context of the plant that it holds (it
    carries no state of its own and has the plant's default parameters).
    """

    def __init__(self, plant: MultibodyPlant, coordinate: TaskCoordinate):
        super().__init__()
        _check_plant("TaskCoordinateSystem", plant)
        if not isinstance(coordinate, TaskCoordinate):
            raise ValueError(
                f"TaskCoordinateSystem.coordinate: expected a TaskCoordinate, got {coordinate!r}"
            )
        self._plant = plant
        self._coordinate = coordinate
        self._plant_context = plant.CreateDefaultContext()
        self.set_name(f"{coordinate.name}.task_coordinate")
        self._plant_state = self.DeclareVectorInputPort(
            name="plant_state", size=plant.num_positions() + plant.num_velocities())
        n, m = coordinate.num_y, coordinate.num_ydot
        self._task_state = self.DeclareVectorOutputPort(
            "task_state", n + m, self._calc_task_state,
            prerequisites_of_calc={self._plant_state.ticket()})
        state = {self._task_state.cache_entry().ticket()}
        self._y = self.DeclareVectorOutputPort(
            "y", n, lambda c, out: out.SetFromVector(self._task_state.Eval(c)[:n]),
            prerequisites_of_calc=state)
        self._ydot = self.DeclareVectorOutputPort(
            "ydot", m, lambda c, out: out.SetFromVector(self._task_state.Eval(c)[n:]),
            prerequisites_of_calc=state)

    @property
    def coordinate(self) -> TaskCoordinate:
        return self._coordinate

    def get_plant_state_input_port(self):
        return self._plant_state

    def get_y_output_port(self):
        return self._y

    def get_ydot_output_port(self):
        return self._ydot

    def get_task_state_output_port(self):
        return self._task_state

    def _calc_task_state(self, context: Context, output: BasicVector) -> None:
        x = self._plant_state.Eval(context)
        if not np.isfinite(x).all():
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the plant_state "
                f"input is not finite"
            )
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        y, J, _ = self._coordinate.CalcAll(self._plant, self._plant_context)
        output.SetFromVector(np.concatenate([y, J @ x[self._plant.num_positions():]]))


class TaskKinematics(LeafSystem):
    """Every task coordinate of a hierarchy on one plant, evaluated once per plant state.

    .. pydrake_system::

        name: TaskKinematics
        input_ports:
        - plant_state
        - generalized_acceleration (optional)
        output_ports:
        - task_states
        - next_task_states
        - jacobians

    Coordinates that always agree (same :meth:`TaskCoordinate.EquivalenceKey`) are evaluated
    once; :meth:`coordinate_index` maps each coordinate given to its evaluated one. For the
    K evaluated coordinates, in order:

    - ``task_states`` (sum_k num_y_k + num_ydot_k): [y_0; ydot_0; y_1; ydot_1; ...], with
      ydot = J v; :meth:`task_state_slice` gives coordinate k's part. Every movement
      primitive reads the whole vector, each part its own block of it.
    - ``jacobians`` (abstract): the tuple (J, Jdot v) of the stacked Jacobians
      (sum_k num_ydot_k x nv) and biases (sum_k num_ydot_k), rows in the same order;
      :meth:`rows` gives coordinate k's rows. It is what the task-space controller reads.
    - ``next_task_states``: the task states with each ydot replaced by J v+, v+ = v + h vdot
      the velocity with which a discrete plant of step h = ``time_step`` moves its positions
      over the coming step (vdot: the ``generalized_acceleration`` input, the plant's output
      of that name). A movement primitive that advances with the plant's step reads it in its
      update, so that its prediction moves with y as the plant will move it (with the
      velocity before the step, a semi-implicit plant's accelerations would show as a
      prediction error of T_p h vdot). Only updates read it: the plant's acceleration depends
      on its actuation, which the controller computes from the primitives' outputs.

    Both come from one evaluation per plant state (a cache entry on the plant state input):
    the plant's pose, Jacobian and bias of each moving frame that the coordinates name, on a
    scratch context of the plant that the system holds, and one call of the compiled kernel
    for all coordinates. With a discrete plant they are computed once per plant step; neither
    depends on the time or on any state of the hierarchy. The arrays of ``jacobians`` are the
    cache's own; a consumer must not modify them. :meth:`CalcBiases` gives the biases at
    another plant state (the controller's followed velocity).
    """

    def __init__(self, plant: MultibodyPlant, coordinates: Sequence[TaskCoordinate],
                 *, time_step: float | None = None):
        """
        Args:
            time_step: h of ``next_task_states``; default the plant's.
        """
        super().__init__()
        _check_plant("TaskKinematics", plant)
        self.set_name("task_kinematics")
        self._time_step = float(plant.time_step() if time_step is None else time_step)
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._nq = plant.num_positions()
        nv = plant.num_velocities()
        self._coordinates: list[TaskCoordinate] = []
        self._index: dict[str, int] = {}
        first: dict[object, int] = {}
        for coordinate in coordinates:
            if not isinstance(coordinate, TaskCoordinate):
                raise ValueError(
                    f"TaskKinematics.coordinates: expected TaskCoordinate objects, got "
                    f"{coordinate!r}"
                )
            if coordinate.name in self._index:
                raise ValueError(
                    f"TaskKinematics.coordinates: the name {coordinate.name!r} repeats"
                )
            key = coordinate.EquivalenceKey()
            if key is not None and key in first:
                self._index[coordinate.name] = first[key]
                continue
            k = len(self._coordinates)
            self._coordinates.append(coordinate)
            self._index[coordinate.name] = k
            if key is not None:
                first[key] = k
        self._evaluator = CoordinateEvaluator(plant, self._coordinates)
        self._state_sizes = self._evaluator.state_sizes
        self._state_starts = np.concatenate([[0], np.cumsum(self._state_sizes)]).astype(int)
        self._row_starts = np.concatenate(
            [[0], np.cumsum(self._evaluator.row_sizes)]).astype(int)
        num_rows = int(self._row_starts[-1])
        self._plant_state = self.DeclareVectorInputPort(
            name="plant_state", size=plant.num_positions() + nv
        )
        self._cache = self.DeclareCacheEntry(
            description="task states, Jacobians and biases",
            value_producer=self._value_producer(num_rows, nv),
            prerequisites_of_calc={self._plant_state.ticket()},
        )
        tickets = {self._cache.ticket()}
        self._task_states = self.DeclareVectorOutputPort(
            "task_states", int(self._state_starts[-1]),
            callback(self, "task_states", self._calc_task_states),
            prerequisites_of_calc=tickets,
        )
        self._jacobians = self.DeclareAbstractOutputPort(
            "jacobians",
            lambda: AbstractValue.Make((np.zeros((num_rows, nv)), np.zeros(num_rows))),
            callback(self, "jacobians", self._calc_jacobians),
            prerequisites_of_calc=tickets,
        )
        self._acceleration = self.DeclareVectorInputPort("generalized_acceleration", nv)
        # Where each coordinate's ydot sits in the task states, row by row.
        self._ydot_index = np.concatenate([
            np.arange(int(self._state_starts[k]) + c.num_y, int(self._state_starts[k + 1]))
            for k, c in enumerate(self._coordinates)]).astype(int)
        self._next_task_states = self.DeclareVectorOutputPort(
            "next_task_states", int(self._state_starts[-1]),
            callback(self, "next_task_states", self._calc_next_task_states),
            prerequisites_of_calc={self._cache.ticket(), self._acceleration.ticket()},
        )
        self._bias_context = None
        self._bias_evaluator = None

    def _value_producer(self, num_rows: int, nv: int):
        from pydrake.systems.framework import ValueProducer

        return ValueProducer(
            allocate=lambda: AbstractValue.Make(
                (np.zeros(int(self._state_starts[-1])), np.zeros((num_rows, nv)),
                 np.zeros(num_rows))),
            calc=callback(self, "kinematics", self._calc_all),
        )

    @property
    def coordinates(self) -> tuple[TaskCoordinate, ...]:
        """The K evaluated coordinates, in output order."""
        return tuple(self._coordinates)

    @property
    def task_state_sizes(self) -> list[int]:
        """num_y + num_ydot of each evaluated coordinate, in output order."""
        return list(self._state_sizes)

    def coordinate_index(self, name: str) -> int:
        """k of the evaluated coordinate that the coordinate named ``name`` maps to."""
        if name not in self._index:
            raise ValueError(
                f"TaskKinematics: unknown coordinate {name!r}; the coordinates are "
                f"{list(self._index)}"
            )
        return self._index[name]

    def task_state_slice(self, k: int) -> slice:
        return slice(int(self._state_starts[k]), int(self._state_starts[k + 1]))

    def rows(self, k: int) -> slice:
        return slice(int(self._row_starts[k]), int(self._row_starts[k + 1]))

    def get_plant_state_input_port(self):
        return self._plant_state

    def get_task_states_output_port(self):
        return self._task_states

    def get_jacobians_output_port(self):
        return self._jacobians

    def get_generalized_acceleration_input_port(self):
        return self._acceleration

    def get_next_task_states_output_port(self):
        return self._next_task_states

    @property
    def time_step(self) -> float:
        return self._time_step

    def _calc_all(self, context: Context, abstract_value) -> None:
        x = self._plant_state.Eval(context)
        if not np.isfinite(x).all():
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the plant_state "
                f"input is not finite"
            )
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        states, J, bias = self._evaluator.Evaluate(self._plant_context)
        out_states, out_J, out_bias = abstract_value.get_mutable_value()
        out_states[:] = states
        out_J[:] = J
        out_bias[:] = bias

    def _calc_task_states(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._cache.Eval(context)[0])

    def _calc_jacobians(self, context: Context, output) -> None:
        _, J_all, bias = self._cache.Eval(context)
        output.set_value((J_all, bias))

    def _calc_next_task_states(self, context: Context, output: BasicVector) -> None:
        states, J_all, _ = self._cache.Eval(context)
        v_next = (self._plant_state.Eval(context)[self._nq:]
                  + self._time_step * self._acceleration.Eval(context))
        out = output.get_mutable_value()
        out[:] = states
        out[self._ydot_index] = J_all @ v_next

    def CalcBiases(self, x: np.ndarray) -> np.ndarray:
        """Jdot v of every evaluated coordinate at the plant state ``x`` (a copy), on a
        scratch context of its own."""
        if self._bias_context is None:
            self._bias_context = self._plant.CreateDefaultContext()
            self._bias_evaluator = CoordinateEvaluator(self._plant, self._coordinates)
        self._plant.SetPositionsAndVelocities(self._bias_context, x)
        return self._bias_evaluator.Evaluate(self._bias_context)[2].copy()
