"""Task coordinates y = s(x) on which movement primitives live (paper Section II).

A task coordinate selects the part y of the full state that an MP acts on, for instance the
hand position in the object's frame ("XYZ Hand-Object" of paper Fig. 3). Each one provides,
for a MultibodyPlant and a context of that plant,

- ``y`` (``num_y``): the coordinate itself,
- ``J`` (``num_ydot`` x ``plant.num_velocities()``): the task Jacobian, ydot = J v,
- ``Jdot v`` (``num_ydot``): the bias acceleration, ydotdot = J vdot + Jdot v,

which is what the task-space inverse dynamics (paper Eq. 2) needs. The classes hold no state
and no Context of their own; they are evaluated on the plant and a context the caller owns.
:class:`TaskCoordinateSystem` wraps one of them as a LeafSystem with outputs ``y`` and ``ydot``.

Jacobians are taken with respect to the plant's generalized velocities v (not qdot), over all
velocities of the plant, including those of free objects: a coordinate relative to the book
moves when the book moves.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, Joint, RigidBody
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from drake_hds.errors import SimulationDivergedError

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

    @abc.abstractmethod
    def CalcY(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns y, shape (num_y,)."""

    @abc.abstractmethod
    def CalcJacobian(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns J, shape (num_ydot, plant.num_velocities()), with ydot = J v."""

    @abc.abstractmethod
    def CalcBias(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns Jdot v, shape (num_ydot,): the task acceleration when vdot = 0."""

    def CalcYdot(self, plant: MultibodyPlant, plant_context: Context) -> np.ndarray:
        """Returns ydot = J v, shape (num_ydot,)."""
        return self.CalcJacobian(plant, plant_context) @ plant.GetVelocities(plant_context)

    def CalcAll(
        self, plant: MultibodyPlant, plant_context: Context, memo: dict | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, J, Jdot v) in one call; the same values as CalcY, CalcJacobian and CalcBias.

        ``memo`` is a dict that the caller empties whenever the plant state changes; a
        coordinate may keep there what other coordinates of the same pass can reuse (an
        object's heading frame, say), under keys of its own.
        """
        return (
            self.CalcY(plant, plant_context),
            self.CalcJacobian(plant, plant_context),
            self.CalcBias(plant, plant_context),
        )

    def EquivalenceKey(self):
        """A hashable value that two coordinates share only if they always give the same y, J
        and Jdot v (same class, plant, frames and points), or None: never shared.

        A consumer of several coordinates (the task-space controller) evaluates equivalent
        ones once. Each class here returns a key for its own exact type only, so that a
        subclass with further parameters is never taken for its base.
        """
        return None


class RelativePosition(TaskCoordinate):
    """Position of a point Q of frame B measured and expressed in frame A: y = p_AQ_A (3,).

    With A the object's (book's) body frame and B the hand frame this is the paper's
    "XYZ Hand-Object" coordinate p_OH_O. ydot = v_AQ_A is Q's velocity in A (the time
    derivative of the components of p_AQ in A), so num_ydot = num_y = 3. Units: m, m/s.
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
        p = np.asarray(p_BQ_B, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"{where}.p_BQ_B: expected 3 finite numbers, got {p_BQ_B!r}")
        self._p_BQ_B = p.reshape(3, 1)
        self.num_y = 3
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not RelativePosition:
            return None
        return (
            RelativePosition,
            id(self._plant),
            int(self._frame_A.index()),
            int(self._frame_B.index()),
            tuple(self._p_BQ_B.ravel().tolist()),
        )

    def CalcY(self, plant, plant_context):
        return plant.CalcPointsPositions(
            plant_context, self._frame_B, self._p_BQ_B, self._frame_A
        ).reshape(3)

    def CalcJacobian(self, plant, plant_context):
        return plant.CalcJacobianTranslationalVelocity(
            plant_context, _kV, self._frame_B, self._p_BQ_B, self._frame_A, self._frame_A
        )

    def CalcBias(self, plant, plant_context):
        return plant.CalcBiasTranslationalAcceleration(
            plant_context, _kV, self._frame_B, self._p_BQ_B, self._frame_A, self._frame_A
        ).reshape(3)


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
        self.num_y = 4
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not RelativeOrientation:
            return None
        return (
            RelativeOrientation,
            id(self._plant),
            int(self._frame_A.index()),
            int(self._frame_B.index()),
        )

    def CalcY(self, plant, plant_context):
        R_AB = self._frame_B.CalcRotationMatrix(plant_context, self._frame_A)
        q = R_AB.ToQuaternion().wxyz()
        return -q if q[0] < 0 else q

    def CalcJacobian(self, plant, plant_context):
        return plant.CalcJacobianAngularVelocity(
            plant_context, _kV, self._frame_B, self._frame_A, self._frame_A
        )

    def CalcBias(self, plant, plant_context):
        return plant.CalcBiasSpatialAcceleration(
            plant_context, _kV, self._frame_B, np.zeros(3), self._frame_A, self._frame_A
        ).rotational()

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


class OrientationInReference(TaskCoordinate):
    """A :class:`RelativeOrientation` of frame B measured in a reference frame R fixed to A.

    y = quaternion (w, x, y, z) of R_RB = R_RA R_AB with w >= 0 (4), ydot = w_AB_R = R_RA w_AB_A
    (3), J = R_RA J_A and Jdot v = R_RA (Jdot v)_A, since R_RA is constant. Choose R at (or
    near) the orientation an attractor aims for: the quaternion changes sign where R_RB passes
    a half turn, which must not happen near the goal.
    """

    def __init__(self, plant, *, name: str, frame_A: Frame, frame_B: Frame, R_AR: RotationMatrix):
        self._relative = RelativeOrientation(plant, name=name, frame_A=frame_A, frame_B=frame_B)
        self.name = name
        self.num_y = 4
        self.num_ydot = 3
        self._frame_A = frame_A
        self._frame_B = frame_B
        self._R_RA = R_AR.inverse()
        self._R_RA_matrix = self._R_RA.matrix()
        # CalcAll's memo key: orientations of B in references fixed to one frame A share
        # R_AB, J and Jdot v in A.
        self._memo_key = ("relative_orientation", self._relative.EquivalenceKey())

    def EquivalenceKey(self):
        if type(self) is not OrientationInReference:
            return None
        return (
            OrientationInReference,
            self._relative.EquivalenceKey(),
            tuple(np.round(self._R_RA_matrix, 12).ravel()),
        )

    def CalcY(self, plant, plant_context):
        R_AB = self._frame_B.CalcRotationMatrix(plant_context, self._frame_A)
        q = (self._R_RA @ R_AB).ToQuaternion().wxyz()
        return -q if q[0] < 0 else q

    def CalcJacobian(self, plant, plant_context):
        return self._R_RA_matrix @ self._relative.CalcJacobian(plant, plant_context)

    def CalcBias(self, plant, plant_context):
        return self._R_RA_matrix @ self._relative.CalcBias(plant, plant_context)

    def CalcAll(self, plant, plant_context, memo=None):
        key = self._memo_key
        if memo is None or key not in memo:
            relative = self._relative
            value = (
                self._frame_B.CalcRotationMatrix(plant_context, self._frame_A),
                relative.CalcJacobian(plant, plant_context),
                relative.CalcBias(plant, plant_context),
            )
            if memo is not None:
                memo[key] = value
        R_AB, J_A, bias_A = memo[key] if memo is not None else value
        q = (self._R_RA @ R_AB).ToQuaternion().wxyz()
        return -q if q[0] < 0 else q, self._R_RA_matrix @ J_A, self._R_RA_matrix @ bias_A


_EZ = np.array([0.0, 0.0, 1.0])
_ORIGIN = np.zeros((3, 1))
#: ``axes="heading"`` uses A's y axis where A's x axis is this close to the vertical [deg].
HEADING_FALLBACK_DEG = 10.0
_HEADING_FALLBACK_RHO2 = math.sin(math.radians(HEADING_FALLBACK_DEG)) ** 2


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

    def __init__(
        self,
        plant: MultibodyPlant,
        frame_A: Frame,
        axes: str,
        p_AP_A,
        frame_F: Frame = None,
        origin_on_top: bool = True,
    ):
        if axes not in ("heading", "across", "world"):
            raise ValueError(f"axes: expected 'heading', 'across' or 'world', got {axes!r}")
        p = np.asarray(p_AP_A, dtype=float).reshape(-1, 3)
        if p.shape[0] == 0 or not np.all(np.isfinite(p)):
            raise ValueError(f"p_AP_A: expected a non-empty list of 3-vectors, got {p_AP_A!r}")
        if axes == "across" and (frame_F is None or p.shape[0] < 2):
            raise ValueError("axes: 'across' needs the object's box corners and a frame facing")
        self.frame_A = frame_A
        self.axes = axes
        self.p_AP_A = p
        self.frame_F = frame_F
        self.origin_on_top = bool(origin_on_top)
        self._extent = np.ptp(p, axis=0)
        self._world = plant.world_frame()
        facing = None if frame_F is None else int(frame_F.index())
        self._key = (
            int(frame_A.index()), axes, facing, self.origin_on_top,
            tuple(np.round(p, 12).ravel()),
        )
        # The memo keys of the axes, with and without the Jacobians, and of the facing
        # frame's position. The axes depend on the points only through the "across" choice
        # of axis, so heading frames of A with other points or origins share them.
        axes_key = ("heading_axes", self._key[:3], self._key[4] if axes == "across" else None)
        self._axes_keys = {flag: (*axes_key, flag) for flag in (False, True)}
        self._facing_key = ("frame_position", facing)

    def key(self) -> tuple:
        return self._key

    def _x_axis(self, plant_context, X_WA, R_WA, memo) -> tuple[np.ndarray, bool]:
        """(v, turned): the axis of A whose horizontal direction gives psi, and whether psi
        is that direction's heading less 90 deg (the fallback of ``axes="heading"``)."""
        if self.axes == "heading":
            x = R_WA[:, 0]
            x0, x1 = float(x[0]), float(x[1])
            if x0 * x0 + x1 * x1 >= _HEADING_FALLBACK_RHO2:
                return x, False
            return R_WA[:, 1], True
        vertical = [abs(value) for value in R_WA[2].tolist()]
        up = vertical.index(max(vertical))  # the first of equal maxima, as np.argmax
        j, k = (i for i in range(3) if i != up)
        x = R_WA[:, j if self._extent[j] <= self._extent[k] else k]
        p_WF = memo.get(self._facing_key) if memo is not None else None
        if p_WF is None:
            p_WF = self.frame_F.CalcPoseInWorld(plant_context).translation()
            if memo is not None:
                memo[self._facing_key] = p_WF
        d0, d1, _ = (p_WF - X_WA.translation()).tolist()
        x0, x1 = float(x[0]), float(x[1])
        # y = e_z x x = (-x_y, x_x, 0) towards the facing frame.
        return (x if -x1 * d0 + x0 * d1 >= 0.0 else -x), False

    def CalcMemo(self, plant, plant_context, memo: dict | None):
        """Calc with Jacobians, its parts kept in ``memo`` (see TaskCoordinate.CalcAll) for
        other coordinates on the same heading frame (the axes whatever the origin)."""
        return self._calc(plant, plant_context, True, memo)

    def Calc(self, plant, plant_context, with_jacobians: bool):
        """(p_WO, R_WAh (3x3), J_v_WO (3 x nv) or None, J_psi (1 x nv) or None)."""
        return self._calc(plant, plant_context, with_jacobians, None)

    def _calc(self, plant, plant_context, with_jacobians: bool, memo: dict | None):
        axes_key = self._axes_keys[with_jacobians]
        if memo is not None and axes_key in memo:
            X_WA, R_WA, R_WAh, Jw_WA, J_psi = memo[axes_key]
        else:
            X_WA, R_WA, R_WAh, Jw_WA, J_psi = self._axes(
                plant, plant_context, with_jacobians, memo)
            if memo is not None:
                memo[axes_key] = (X_WA, R_WA, R_WAh, Jw_WA, J_psi)
        r = R_WA @ self.p_AP_A.T
        heights = r[2].tolist()
        i = heights.index(max(heights))  # the first of equal maxima, as np.argmax
        p_WO = X_WA.translation().copy()
        if self.origin_on_top:
            p_WO[2] += heights[i]
        if not with_jacobians:
            return p_WO, R_WAh, None, None
        W = self._world
        Jv_WO = plant.CalcJacobianTranslationalVelocity(
            plant_context, _kV, self.frame_A, _ORIGIN, W, W
        )
        if self.origin_on_top:
            # d/dt (R_WA p_AP)_z = w_WA . (r x e_z) for the highest point P, r x e_z =
            # (r_y, -r_x, 0).
            Jv_WO[2] += float(r[1, i]) * Jw_WA[0] - float(r[0, i]) * Jw_WA[1]
        return p_WO, R_WAh, Jv_WO, J_psi

    def _axes(self, plant, plant_context, with_jacobians: bool, memo: dict | None = None):
        """(X_WA, R_WA (3x3), R_WAh, Jw_WA, J_psi)."""
        X_WA = self.frame_A.CalcPoseInWorld(plant_context)
        R_WA = X_WA.rotation().matrix()
        if self.axes != "world":
            x, turned = self._x_axis(plant_context, X_WA, R_WA, memo)
            x0, x1, x2 = x.tolist()
            rho2 = x0 * x0 + x1 * x1
            if not rho2 > 1e-10:  # only a non-finite pose: the axes above are never vertical
                raise SimulationDivergedError(
                    f"frame '{self.frame_A.name()}': its pose is not finite, so its heading "
                    f"frame is undefined"
                )
            c, s = x0 / math.sqrt(rho2), x1 / math.sqrt(rho2)
            if turned:  # psi - 90 deg: (cos, sin) -> (sin, -cos)
                c, s = s, -c
            R_WAh = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        else:
            x, rho2 = None, 1.0
            R_WAh = np.eye(3)
        if not with_jacobians:
            return X_WA, R_WA, R_WAh, None, None
        W = self._world
        Jw_WA = plant.CalcJacobianAngularVelocity(plant_context, _kV, self.frame_A, W, W)
        if x is not None:
            # psidot = w_z - x_z (x_x w_x + x_y w_y) / rho^2 for x turning with w = w_WA.
            J_psi = Jw_WA[2] - x2 * (x0 * Jw_WA[0] + x1 * Jw_WA[1]) / rho2
        else:
            J_psi = None
        return X_WA, R_WA, R_WAh, Jw_WA, J_psi


class PositionInHeadingFrame(TaskCoordinate):
    """Position of a point Q of frame B relative to an object frame A, in A's heading frame.

    y = R_AhW (p_WQ - p_WO) (3, m), with the heading frame Ah and the anchor O of
    :class:`_HeadingFrame`: the hand's position "in front of", "beside" and "above" the
    object, which keeps its meaning when the object tips over or turns on the table.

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
        p = np.asarray(p_BQ_B, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"{where}.p_BQ_B: expected 3 finite numbers, got {p_BQ_B!r}")
        self._p_BQ_B = p.reshape(3, 1)
        try:
            self._heading = _HeadingFrame(plant, frame_A, axes, p_AP_A, frame_F, origin_on_top)
        except ValueError as e:
            raise ValueError(f"{where}.{e}") from None
        self.num_y = 3
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not PositionInHeadingFrame:
            return None
        return (
            PositionInHeadingFrame,
            id(self._plant),
            self._heading.key(),
            int(self._frame_B.index()),
            tuple(self._p_BQ_B.ravel().tolist()),
        )

    def _p_WQ(self, plant, plant_context) -> np.ndarray:
        return plant.CalcPointsPositions(
            plant_context, self._frame_B, self._p_BQ_B, plant.world_frame()
        ).reshape(3)

    @staticmethod
    def _subtract_turn(J: np.ndarray, y: np.ndarray, J_psi: np.ndarray) -> None:
        """J -= (e_z x y) J_psi in place, with e_z x y = (-y_1, y_0, 0), row by row (its
        third row is 0)."""
        y0, y1 = float(y[0]), float(y[1])
        J[0] -= (-y1) * J_psi
        J[1] -= y0 * J_psi

    def CalcAll(self, plant, plant_context, memo=None):
        p_WO, R_WAh, Jv_WO, J_psi = self._heading.CalcMemo(plant, plant_context, memo)
        W = plant.world_frame()
        R_AhW = R_WAh.T
        y = R_AhW @ (self._p_WQ(plant, plant_context) - p_WO)
        Jv_WQ = plant.CalcJacobianTranslationalVelocity(
            plant_context, _kV, self._frame_B, self._p_BQ_B, W, W
        )
        J = R_AhW @ (Jv_WQ - Jv_WO)
        if J_psi is not None:
            self._subtract_turn(J, y, J_psi)
        a = plant.CalcBiasTranslationalAcceleration(
            plant_context, _kV, self._frame_B, self._p_BQ_B, W, W
        ).reshape(3)
        return y, J, R_AhW @ a

    def CalcY(self, plant, plant_context):
        p_WO, R_WAh, _, _ = self._heading.Calc(plant, plant_context, False)
        return R_WAh.T @ (self._p_WQ(plant, plant_context) - p_WO)

    def CalcJacobian(self, plant, plant_context):
        p_WO, R_WAh, Jv_WO, J_psi = self._heading.Calc(plant, plant_context, True)
        W = plant.world_frame()
        Jv_WQ = plant.CalcJacobianTranslationalVelocity(
            plant_context, _kV, self._frame_B, self._p_BQ_B, W, W
        )
        J = R_WAh.T @ (Jv_WQ - Jv_WO)
        if J_psi is not None:
            y = R_WAh.T @ (self._p_WQ(plant, plant_context) - p_WO)
            self._subtract_turn(J, y, J_psi)
        return J

    def CalcBias(self, plant, plant_context):
        _, R_WAh, _, _ = self._heading.Calc(plant, plant_context, False)
        W = plant.world_frame()
        a = plant.CalcBiasTranslationalAcceleration(
            plant_context, _kV, self._frame_B, self._p_BQ_B, W, W
        ).reshape(3)
        return R_WAh.T @ a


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
        if axes == "world":
            raise ValueError(f"{where}.axes: expected 'heading' or 'across', got 'world'")
        try:
            self._heading = _HeadingFrame(plant, frame_A, axes, p_AP_A, frame_F, False)
        except ValueError as e:
            raise ValueError(f"{where}.{e}") from None
        self._R_RAh = R_AhR.inverse().matrix()
        self.num_y = 4
        self.num_ydot = 3

    def EquivalenceKey(self):
        if type(self) is not OrientationInHeadingFrame:
            return None
        return (
            OrientationInHeadingFrame,
            id(self._plant),
            self._heading.key(),
            int(self._frame_B.index()),
            tuple(np.round(self._R_RAh, 12).ravel()),
        )

    def CalcY(self, plant, plant_context):
        _, R_WAh, _, _ = self._heading.Calc(plant, plant_context, False)
        return self._y(plant_context, R_WAh)

    def _y(self, plant_context, R_WAh) -> np.ndarray:
        R_WB = self._frame_B.CalcRotationMatrixInWorld(plant_context).matrix()
        # A product of rotation matrices: a rotation matrix up to rounding.
        q = RotationMatrix.MakeUnchecked(self._R_RAh @ R_WAh.T @ R_WB).ToQuaternion().wxyz()
        return -q if q[0] < 0 else q

    def CalcAll(self, plant, plant_context, memo=None):
        _, R_WAh, _, J_psi = self._heading.CalcMemo(plant, plant_context, memo)
        W = plant.world_frame()
        R_AhW = R_WAh.T
        Jw_WB = plant.CalcJacobianAngularVelocity(plant_context, _kV, self._frame_B, W, W)
        J = R_AhW @ Jw_WB
        J[2] -= J_psi
        a = plant.CalcBiasSpatialAcceleration(
            plant_context, _kV, self._frame_B, np.zeros(3), W, W
        ).rotational()
        return self._y(plant_context, R_WAh), self._R_RAh @ J, self._R_RAh @ (R_AhW @ a)

    def CalcJacobian(self, plant, plant_context):
        _, R_WAh, _, J_psi = self._heading.Calc(plant, plant_context, True)
        W = plant.world_frame()
        Jw_WB = plant.CalcJacobianAngularVelocity(plant_context, _kV, self._frame_B, W, W)
        return self._R_RAh @ (R_WAh.T @ Jw_WB - np.outer(_EZ, J_psi))

    def CalcBias(self, plant, plant_context):
        _, R_WAh, _, _ = self._heading.Calc(plant, plant_context, False)
        W = plant.world_frame()
        a = plant.CalcBiasSpatialAcceleration(
            plant_context, _kV, self._frame_B, np.zeros(3), W, W
        ).rotational()
        return self._R_RAh @ (R_WAh.T @ a)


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
        self._J = np.zeros((self.num_ydot, plant.num_velocities()))
        self._J[np.arange(self.num_ydot), self.velocity_indices] = 1.0

    def EquivalenceKey(self):
        if type(self) is not JointPositions:
            return None
        return (JointPositions, id(self._plant), tuple(self.velocity_indices.tolist()))

    def CalcY(self, plant, plant_context):
        return plant.GetPositions(plant_context)[self._q_index]

    def CalcJacobian(self, plant, plant_context):
        return self._J.copy()

    def CalcBias(self, plant, plant_context):
        return np.zeros(self.num_ydot)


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
        self._frame_B = body.body_frame()
        self._p_BQ_B = np.asfortranarray(p.T)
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
            tuple(self._p_BQ_B.T.ravel().tolist()),
        )

    def _lowest(self, plant, plant_context) -> tuple[int, float]:
        z = plant.CalcPointsPositions(
            plant_context, self._frame_B, self._p_BQ_B, plant.world_frame()
        )[2]
        i = int(np.argmin(z))
        return i, float(z[i])

    def CalcY(self, plant, plant_context):
        return np.array([self._lowest(plant, plant_context)[1] - self._table_top_height])

    def CalcJacobian(self, plant, plant_context):
        i, _ = self._lowest(plant, plant_context)
        W = plant.world_frame()
        Jv = plant.CalcJacobianTranslationalVelocity(
            plant_context, _kV, self._frame_B, self._p_BQ_B[:, i : i + 1], W, W
        )
        return Jv[2:3, :]

    def CalcBias(self, plant, plant_context):
        i, _ = self._lowest(plant, plant_context)
        W = plant.world_frame()
        a = plant.CalcBiasTranslationalAcceleration(
            plant_context, _kV, self._frame_B, self._p_BQ_B[:, i : i + 1], W, W
        )
        return a[2:3, 0]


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

    def CalcY(self, plant, plant_context):
        return self._position.CalcY(plant, plant_context)[2:3]

    def CalcJacobian(self, plant, plant_context):
        return self._position.CalcJacobian(plant, plant_context)[2:3]

    def CalcBias(self, plant, plant_context):
        return self._position.CalcBias(plant, plant_context)[2:3]


class TaskCoordinateSystem(LeafSystem):
    """Evaluates a :class:`TaskCoordinate` on the plant state: outputs y and ydot = J v.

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
    (:func:`~drake_hds.primitives.movement_primitive.connect_task_state` uses it). All three
    depend on the input only (no state of their own, not the time), so an MP wired to them
    forms no algebraic loop with a discrete plant, whose state output has no direct
    feedthrough, and its caches stay valid while the plant state does not change.

    The system evaluates the coordinate on a scratch context of the plant that it holds: that
    context carries no state of its own (it is overwritten with the input on every
    evaluation), and it has the plant's default parameters.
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
        self._nx = plant.num_positions() + plant.num_velocities()
        self.set_name(f"{coordinate.name}.task_coordinate")
        self._plant_state = self.DeclareVectorInputPort(name="plant_state", size=self._nx)
        # y and ydot from one update of the scratch context per plant state.
        self._y_ydot_cache = self.DeclareCacheEntry(
            description="y and ydot",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    (np.zeros(coordinate.num_y), np.zeros(coordinate.num_ydot))
                ),
                calc=self._calc_y_ydot,
            ),
            prerequisites_of_calc={self._plant_state.ticket()},
        )
        tickets = {self._y_ydot_cache.ticket()}
        self._y = self.DeclareVectorOutputPort(
            name="y",
            size=coordinate.num_y,
            calc=self._calc_y,
            prerequisites_of_calc=tickets,
        )
        self._ydot = self.DeclareVectorOutputPort(
            name="ydot",
            size=coordinate.num_ydot,
            calc=self._calc_ydot,
            prerequisites_of_calc=tickets,
        )
        # Computed on its own, not from the cache: an MP reads only this port, so each
        # evaluation is one callback.
        self._task_state = self.DeclareVectorOutputPort(
            name="task_state",
            size=coordinate.num_y + coordinate.num_ydot,
            calc=self._calc_task_state,
            prerequisites_of_calc={self._plant_state.ticket()},
        )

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

    def _update_plant_context(self, context: Context) -> None:
        x = self._plant_state.Eval(context)
        if not np.isfinite(x).all():
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the plant_state "
                f"input is not finite"
            )
        self._plant.SetPositionsAndVelocities(self._plant_context, x)

    def _calc_y_ydot(self, context: Context, abstract_value) -> None:
        self._update_plant_context(context)
        plant, plant_context, coordinate = self._plant, self._plant_context, self._coordinate
        abstract_value.set_value(
            (coordinate.CalcY(plant, plant_context), coordinate.CalcYdot(plant, plant_context))
        )

    def _calc_y(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._y_ydot_cache.Eval(context)[0])

    def _calc_ydot(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._y_ydot_cache.Eval(context)[1])

    def _calc_task_state(self, context: Context, output: BasicVector) -> None:
        self._update_plant_context(context)
        plant, plant_context, coordinate = self._plant, self._plant_context, self._coordinate
        output.SetFromVector(
            np.concatenate(
                [coordinate.CalcY(plant, plant_context), coordinate.CalcYdot(plant, plant_context)]
            )
        )


class TaskKinematics(LeafSystem):
    """Every task coordinate of a hierarchy on one plant, evaluated once per plant state.

    .. pydrake_system::

        name: TaskKinematics
        input_ports:
        - plant_state
        output_ports:
        - task_states
        - jacobians

    Coordinates that always agree (same :meth:`TaskCoordinate.EquivalenceKey`) are evaluated
    once; :meth:`coordinate_index` maps each coordinate given to its evaluated one. For the
    K evaluated coordinates, in order:

    - ``task_states`` (sum_k num_y_k + num_ydot_k): [y_0; ydot_0; y_1; ydot_1; ...], with
      ydot = J v; :meth:`task_state_slice` gives coordinate k's part. It is what the
      movement primitives read (a Demultiplexer with :attr:`task_state_sizes` splits it).
    - ``jacobians`` (abstract): the tuple (J, Jdot v) of the stacked Jacobians
      (sum_k num_ydot_k x nv) and biases (sum_k num_ydot_k), rows in the same order;
      :meth:`rows` gives coordinate k's rows. It is what the task-space controller reads.

    Both come from one pass over the coordinates on a scratch context of the plant that the
    system holds (one SetPositionsAndVelocities per plant state), cached on the plant state
    input: with a discrete plant they are computed once per plant step, and neither depends
    on the time or on any state of the hierarchy. The arrays of ``jacobians`` are the cache's
    own; a consumer must not modify them.
    """

    def __init__(self, plant: MultibodyPlant, coordinates: Sequence[TaskCoordinate]):
        super().__init__()
        _check_plant("TaskKinematics", plant)
        self.set_name("task_kinematics")
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._nv = plant.num_velocities()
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
        self._state_sizes = [c.num_y + c.num_ydot for c in self._coordinates]
        self._state_starts = np.concatenate([[0], np.cumsum(self._state_sizes)]).astype(int)
        ydot_sizes = [c.num_ydot for c in self._coordinates]
        self._row_starts = np.concatenate([[0], np.cumsum(ydot_sizes)]).astype(int)
        num_rows = int(self._row_starts[-1])
        # Per evaluated coordinate: (coordinate, its rows of J, its y and its ydot in the
        # task states), as slices.
        self._layout = [
            (
                coordinate,
                slice(int(self._row_starts[k]), int(self._row_starts[k + 1])),
                slice(int(self._state_starts[k]), int(self._state_starts[k]) + coordinate.num_y),
                slice(int(self._state_starts[k]) + coordinate.num_y,
                      int(self._state_starts[k + 1])),
            )
            for k, coordinate in enumerate(self._coordinates)
        ]
        self._plant_state = self.DeclareVectorInputPort(
            name="plant_state", size=plant.num_positions() + plant.num_velocities()
        )
        self._cache = self.DeclareCacheEntry(
            description="task states, Jacobians and biases",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    (np.zeros(int(self._state_starts[-1])), np.zeros((num_rows, self._nv)),
                     np.zeros(num_rows))
                ),
                calc=self._calc_all,
            ),
            prerequisites_of_calc={self._plant_state.ticket()},
        )
        tickets = {self._cache.ticket()}
        self._task_states = self.DeclareVectorOutputPort(
            "task_states", int(self._state_starts[-1]), self._calc_task_states,
            prerequisites_of_calc=tickets,
        )
        self._jacobians = self.DeclareAbstractOutputPort(
            "jacobians",
            lambda: AbstractValue.Make((np.zeros((num_rows, self._nv)), np.zeros(num_rows))),
            self._calc_jacobians,
            prerequisites_of_calc=tickets,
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

    def _calc_all(self, context: Context, abstract_value) -> None:
        x = self._plant_state.Eval(context)
        if not np.isfinite(x).all():
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the plant_state "
                f"input is not finite"
            )
        plant, pc = self._plant, self._plant_context
        plant.SetPositionsAndVelocities(pc, x)
        v = x[plant.num_positions():]
        states, J_all, bias = abstract_value.get_mutable_value()
        memo = {}
        for coordinate, rows, y_part, ydot_part in self._layout:
            y, J, b = coordinate.CalcAll(plant, pc, memo)
            J_all[rows] = J
            bias[rows] = b
            states[y_part] = y
            states[ydot_part] = J @ v

    def _calc_task_states(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._cache.Eval(context)[0])

    def _calc_jacobians(self, context: Context, output) -> None:
        _, J_all, bias = self._cache.Eval(context)
        output.set_value((J_all, bias))
