"""Linear attractor with velocity saturation: the MPs of the paper's experiments (Section IV)."""

from __future__ import annotations

import math

import numpy as np

from drake_hds.primitives.config import LinearAttractorConfig, OrientationAttractorConfig
from drake_hds.primitives.movement_primitive import MovementPrimitive


class LinearAttractorPrimitive(MovementPrimitive):
    """ydot_des = sat(K (y* - y)), g = min(1, |y* - y| / goal_range)   (paper Eq. 1).

    The saturation keeps the direction: sat(v) = v * min(1, v_max / |v|), so the hand moves
    on a straight line in task coordinates towards y*, at most at speed v_max, and converges
    exponentially with rate K inside |y* - y| < v_max / K.

    .. pydrake_system::

        name: LinearAttractorPrimitive
        input_ports:
        - activation
        - task_state
        - situation (only if the responsibility model reads it)
        output_ports:
        - task_command
        - command_weight
        - goal_distance
        - responsibility
        - prediction_error
        - y_hat
        - state

    The ports, the prediction y_hat and the prediction error p are those of
    :class:`~drake_hds.primitives.movement_primitive.MovementPrimitive`.
    """

    def __init__(self, config: LinearAttractorConfig, **kwargs):
        """Builds the MP from a validated copy of ``config`` (which is not modified).

        Keyword arguments are passed to MovementPrimitive (for subclasses).
        """
        config.validate()
        self._K = float(config.gain)
        self._v_max = float(config.max_speed)
        self._inv_goal_range = 1.0 / float(config.goal_range)
        self._latched = config.goal_reference == "latched"
        self._inv_T_L = 1.0 / float(config.latch_time_constant)
        if self._latched:
            if "ds_initial_state" in kwargs:
                raise ValueError(f"{config.name}: a latched goal needs the DS state of its own")
            # The DS state is y_L (n): the command reads it.
            kwargs = dict(kwargs, ds_initial_state=np.zeros(len(config.goal)))
        super().__init__(
            name=config.name,
            goal=config.goal,
            prediction=config.prediction,
            responsibility=config.responsibility,
            command_uses_state=self._latched,
            **kwargs,
        )

    def _target(self, context, xc) -> np.ndarray:
        """y*: the goal parameter, plus y_L for a latched goal."""
        if self._latched:
            return self._goal(context) + xc[self._n :]
        return self._goal(context)

    def _calc_ydot_des(self, context, y, xc) -> np.ndarray:
        v = self._K * (self._target(context, xc) - y)
        speed = math.sqrt(v @ v)
        if speed > self._v_max:
            v *= self._v_max / speed
        return v

    def _calc_goal_distance(self, context, y, xc) -> float:
        e = self._target(context, xc) - y
        return math.sqrt(e @ e) * self._inv_goal_range

    def _calc_ds_derivatives(self, context, y, ydot, xc, a) -> np.ndarray:
        if not self._latched:
            return super()._calc_ds_derivatives(context, y, ydot, xc, a)
        return (1.0 - a) * self._inv_T_L * (y - xc[self._n :])

    def _initialize_ds_state(self, context, y) -> np.ndarray:
        if not self._latched:
            return super()._initialize_ds_state(context, y)
        return np.array(y, dtype=float)


def _quaternion_product(q, p) -> np.ndarray:
    """q p for quaternions (w, x, y, z)."""
    return np.array(_quaternion_product_scalars(*q, *p))


def _quaternion_product_scalars(w1, x1, y1, z1, w2, x2, y2, z2) -> tuple:
    # Written out in scalars: np.cross costs more than the whole product.
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + w2 * x1 + y1 * z2 - z1 * y2,
        w1 * y2 + w2 * y1 + z1 * x2 - x1 * z2,
        w1 * z2 + w2 * z1 + x1 * y2 - y1 * x2,
    )


def _rotation_vector_scalars(q_from, q_to) -> tuple[float, float, float, float]:
    """(x, y, z, norm) of :func:`rotation_vector_between`, in Python floats."""
    w1, x1, y1, z1 = q_to
    w2, x2, y2, z2 = q_from
    # d = q_to conj(q_from).
    d0 = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    d1 = -w1 * x2 + w2 * x1 - y1 * z2 + z1 * y2
    d2 = -w1 * y2 + w2 * y1 - z1 * x2 + x1 * z2
    d3 = -w1 * z2 + w2 * z1 - x1 * y2 + y1 * x2
    if d0 < 0.0:
        d0, d1, d2, d3 = -d0, -d1, -d2, -d3
    s = math.sqrt(d1 * d1 + d2 * d2 + d3 * d3)
    if s < 1e-12:
        k = 2.0 / max(d0, 1e-300)
    else:
        k = 2.0 * math.atan2(s, d0) / s
    vx, vy, vz = k * d1, k * d2, k * d3
    return vx, vy, vz, math.sqrt(vx * vx + vy * vy + vz * vz)


def _conjugate(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def rotation_vector_between(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of R_to R_from^T: axis times angle in [0, pi], in the common frame.

    Quaternions (w, x, y, z), not necessarily normalised.
    """
    q_from = np.asarray(q_from, dtype=float).tolist()
    q_to = np.asarray(q_to, dtype=float).tolist()
    return np.array(_rotation_vector_scalars(q_from, q_to)[:3])


class OrientationAttractorPrimitive(MovementPrimitive):
    """Saturated linear attractor on an orientation (see :class:`OrientationAttractorConfig`).

    y = quaternion (w, x, y, z) of R_AB (n = 4), ydot = w_AB_A (m = 3)::

        e = rotation vector of R_AG R_AB^T,  ydot_des = sat(K e),  g = min(1, |e| / goal_range)

    Prediction on the quaternion, with the kinematics of an angular velocity w expressed in A,
    d(y_hat)/dt = 1/2 (0, v_exp) y_hat + (y - y_hat) / T_p, and p = min(1, angle(y, y_hat) /
    error_scale) with the angle between the two orientations. y and -y are the same
    orientation; p and e take that into account. (The coordinate flips its sign where the
    relative rotation passes a half turn; y_hat then re-converges with T_p.)

    .. pydrake_system::

        name: OrientationAttractorPrimitive
        input_ports:
        - activation
        - task_state
        - situation (only if the responsibility model reads it)
        output_ports:
        - task_command
        - command_weight
        - goal_distance
        - responsibility
        - prediction_error
        - y_hat
        - state
    """

    def __init__(self, config: OrientationAttractorConfig):
        config.validate()
        self._K = float(config.gain)
        self._w_max = float(config.max_speed)
        self._inv_goal_range = 1.0 / float(config.goal_range)
        self._latched = config.goal_reference == "latched"
        self._inv_T_L = 1.0 / float(config.latch_time_constant)
        goal = np.asarray(config.goal, dtype=float)
        super().__init__(
            name=config.name,
            goal=goal / np.linalg.norm(goal),
            prediction=config.prediction,
            responsibility=config.responsibility,
            # A latched goal keeps q_L (4) as DS state, and the command reads it.
            ds_initial_state=np.array([1.0, 0.0, 0.0, 0.0]) if self._latched else (),
            command_uses_state=self._latched,
            num_ydot=3,
        )

    def _target(self, context, xc) -> list[float]:
        """The goal quaternion: the parameter, or the parameter times q_L (latched)."""
        goal = self._goal(context).tolist()
        if not self._latched:
            return goal
        w, x, y, z = xc[4:8].tolist()
        n = math.sqrt(w * w + x * x + y * y + z * z)
        return list(_quaternion_product_scalars(*goal, w / n, x / n, y / n, z / n))

    def _calc_ydot_des(self, context, y, xc) -> np.ndarray:
        ex, ey, ez, angle = _rotation_vector_scalars(y.tolist(), self._target(context, xc))
        K = self._K
        speed = K * angle
        if speed > self._w_max:
            K *= self._w_max / speed
        return np.array([K * ex, K * ey, K * ez])

    def _calc_goal_distance(self, context, y, xc) -> float:
        return (
            _rotation_vector_scalars(y.tolist(), self._target(context, xc))[3]
            * self._inv_goal_range
        )

    def _calc_ds_derivatives(self, context, y, ydot, xc, a) -> np.ndarray:
        if not self._latched:
            return super()._calc_ds_derivatives(context, y, ydot, xc, a)
        q_L = xc[4:8]
        y_near = y if y @ q_L >= 0.0 else -y
        return (1.0 - a) * self._inv_T_L * (y_near - q_L)

    def _initialize_ds_state(self, context, y) -> np.ndarray:
        if not self._latched:
            return super()._initialize_ds_state(context, y)
        return np.array(y, dtype=float)

    def _prediction_rate(self, y_hat, v) -> np.ndarray:
        w, x, y, z = y_hat.tolist()
        vx, vy, vz = v.tolist()
        # 1/2 (0, v) y_hat.
        return np.array(
            [
                -0.5 * (vx * x + vy * y + vz * z),
                0.5 * (vx * w + vy * z - vz * y),
                0.5 * (vy * w + vz * x - vx * z),
                0.5 * (vz * w + vx * y - vy * x),
            ]
        )

    def _prediction_distance(self, y, y_hat) -> float:
        return _rotation_vector_scalars(y_hat.tolist(), y.tolist())[3]
