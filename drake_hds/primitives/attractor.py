"""Linear attractor with velocity saturation: the MPs of the paper's experiments (Section IV)."""

from __future__ import annotations

import math

import numpy as np

from drake_hds.primitives import scalar_math as sm
from drake_hds.primitives.config import LinearAttractorConfig, OrientationAttractorConfig
from drake_hds.primitives.movement_primitive import MovementPrimitive


class LinearAttractorPrimitive(MovementPrimitive):
    """ydot_des = sat(K (y* - y)), g = min(1, |y* - y| / goal_range)   (paper Eq. 1).

    The saturation keeps the direction: sat(v) = v * min(1, v_max / |v|), so the hand moves
    on a straight line in task coordinates towards y*, at most at speed v_max, and converges
    exponentially with rate K inside |y* - y| < v_max / K. With ``avoid`` (an
    :class:`~drake_hds.primitives.config.AvoidBox`), the flow near that box loses its part
    towards the box and goes around it.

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
        avoid = config.avoid
        self._avoid = None if avoid is None else (
            [float(c) for c in avoid.center], [float(h) for h in avoid.half_extents],
            1.0 / float(avoid.influence) ** 2,
        )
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

    def _target(self, goal: list, x: list) -> list:
        """y*: the goal, plus y_L for a latched goal."""
        if self._latched:
            n = self._n
            return [goal[i] + x[n + i] for i in range(n)]
        return goal

    def _command(self, goal, y, x) -> list:
        target = self._target(goal, x)
        K = self._K
        v = [K * (t - y_i) for t, y_i in zip(target, y, strict=True)]
        # sat(v) = v min(1, v_max / |v|), written without a branch or a division by zero.
        scale = self._v_max / sm.maximum(sm.norm(v), self._v_max)
        f = [v_i * scale for v_i in v]
        return f if self._avoid is None else self._around_box(f, y)

    def _around_box(self, f: list, y: list) -> list:
        """f without its part towards the avoided box, weighted by the nearness to it (see
        AvoidBox); o = 0 inside the box leaves f unchanged."""
        center, half, inv_influence2 = self._avoid
        o = [(y_i - c) - sm.clip(y_i - c, -h, h) for y_i, c, h in zip(y, center, half,
                                                                        strict=True)]
        o2 = sm.dot(o, o)
        w = sm.maximum(0.0, 1.0 - o2 * inv_influence2)
        # o / |o|^2 with |o|^2 bounded away from 0: inside the box o = 0 and the term is 0.
        k = w * sm.minimum(0.0, sm.dot(f, o)) / sm.maximum(o2, 1e-12)
        return [f_i - k * o_i for f_i, o_i in zip(f, o, strict=True)]

    def _raw_goal_distance(self, goal, y, x, extra):
        target = self._target(goal, x)
        return sm.norm([t - y_i for t, y_i in zip(target, y, strict=True)]) * self._inv_goal_range

    def _ds_derivatives(self, goal, y, ydot, x, a, extra) -> list:
        if not self._latched:
            return super()._ds_derivatives(goal, y, ydot, x, a, extra)
        n = self._n
        rate = (1.0 - a) * self._inv_T_L
        return [rate * (y[i] - x[n + i]) for i in range(n)]

    def _ds_initial_state(self, y, extra) -> list:
        if not self._latched:
            return super()._ds_initial_state(y, extra)
        return list(y)


def quaternion_product(q, p) -> tuple:
    """q p for quaternions (w, x, y, z), in scalars (floats or Expressions)."""
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = p
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + w2 * x1 + y1 * z2 - z1 * y2,
        w1 * y2 + w2 * y1 + z1 * x2 - x1 * z2,
        w1 * z2 + w2 * z1 + x1 * y2 - y1 * x2,
    )


def _relative_quaternion(q_from, q_to) -> tuple:
    """d = q_to conj(q_from), the rotation from q_from to q_to (in the common frame)."""
    w1, x1, y1, z1 = q_to
    w2, x2, y2, z2 = q_from
    return (
        w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2,
        -w1 * x2 + w2 * x1 - y1 * z2 + z1 * y2,
        -w1 * y2 + w2 * y1 - z1 * x2 + x1 * z2,
        -w1 * z2 + w2 * z1 - x1 * y2 + y1 * x2,
    )


def rotation_angle(q_from, q_to):
    """The angle in [0, pi] of R_to R_from^T, for quaternions (w, x, y, z) of any norm.

    2 atan2(|d_xyz|, |d_w|) of d = q_to conj(q_from): |d_w| takes the shorter of the two
    rotations that d and -d describe. Generic in the scalar type.
    """
    d0, d1, d2, d3 = _relative_quaternion(q_from, q_to)
    return 2.0 * sm.atan2(sm.sqrt(d1 * d1 + d2 * d2 + d3 * d3), abs(d0))


def saturated_rotation_vector_factors(q_from, q_to, gain: float, max_speed: float):
    """(c, d_xyz) with c d_xyz = gain e min(1, max_speed / (gain |e|)), e the rotation vector.

    e is the rotation vector (axis times angle in [0, pi], in the common frame) of
    R_to R_from^T, for quaternions (w, x, y, z) of any norm (the result does not depend on
    their norms). With d = q_to conj(q_from), taken with d_w >= 0 (the sign flip: d and -d
    are the same rotation), e = k d_xyz with k = 2 atan2(s, d_w) / s and s = |d_xyz|, so

        c = sign(d_w) min(gain 2 atan2(s', |d_w|), max_speed) / s',   s' = max(s, 1e-300).

    s' replaces the small-angle branch k = 2 / d_w: atan2(s', w) / s' is 1 / w to rounding
    for every s' << w, and s' > 0 keeps the division defined at s = 0. Generic in the scalar
    type; the sign flip is an if_then_else.
    """
    d0, d1, d2, d3 = _relative_quaternion(q_from, q_to)
    s = sm.maximum(sm.sqrt(d1 * d1 + d2 * d2 + d3 * d3), 1e-300)
    sign = sm.if_then_else(d0 < 0.0, -1.0, 1.0)
    # Divided by sign (+-1, exact) rather than multiplied: a symbolic product costs a pow()
    # per factor when evaluated, a quotient does not.
    c = sm.minimum((2.0 * gain) * sm.atan2(s, abs(d0)), max_speed) / sign / s
    return c, (d1, d2, d3)


def saturated_rotation_vector(q_from, q_to, gain: float, max_speed: float) -> tuple:
    """gain e min(1, max_speed / (gain |e|)) (3,) for e the rotation vector of R_to R_from^T.

    See :func:`saturated_rotation_vector_factors`. Generic in the scalar type.
    """
    c, (d1, d2, d3) = saturated_rotation_vector_factors(q_from, q_to, gain, max_speed)
    return (c * d1, c * d2, c * d3)


def rotation_vector_between(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of R_to R_from^T: axis times angle in [0, pi], in the common frame.

    Quaternions (w, x, y, z), not necessarily normalised.
    """
    q_from = np.asarray(q_from, dtype=float).tolist()
    q_to = np.asarray(q_to, dtype=float).tolist()
    return np.array(saturated_rotation_vector(q_from, q_to, 1.0, math.inf))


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

    _rate_reads_command = False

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

    def _target(self, goal: list, x: list) -> list:
        """The goal quaternion: the goal, or the goal times q_L (latched).

        q_L is not normalised: the rotation vector and the angle do not depend on the norms.
        """
        if not self._latched:
            return goal
        return list(quaternion_product(goal, x[4:8]))

    def _command(self, goal, y, x) -> list:
        c, d = self._command_factors(goal, y, x)
        return [c * d_i for d_i in d]

    def _command_factors(self, goal, y, x):
        """(c, d) with ydot_des = c d (see :func:`saturated_rotation_vector_factors`)."""
        return saturated_rotation_vector_factors(y, self._target(goal, x), self._K, self._w_max)

    def _expected_rate(self, goal, x, task, a, ydot_des) -> list:
        # The kinematic map is linear in v: with ydot_des = c d, the rate of
        # v_exp = a c d + (1 - a) w is a c Q(y_hat) d + (1 - a) Q(y_hat) w. Written so that c
        # enters each element once (a symbolic expression is not shared between elements).
        c, d = self._command_factors(goal, task[:4], x)
        y_hat = x[:4]
        rate_d = self._prediction_rate(y_hat, d)
        rate_w = self._prediction_rate(y_hat, task[4:])
        ac = a * c
        b = 1.0 - a
        return [ac * rate_d[j] + b * rate_w[j] for j in range(4)]

    def _raw_goal_distance(self, goal, y, x, extra):
        return rotation_angle(y, self._target(goal, x)) * self._inv_goal_range

    def _ds_derivatives(self, goal, y, ydot, x, a, extra) -> list:
        if not self._latched:
            return super()._ds_derivatives(goal, y, ydot, x, a, extra)
        q_L = x[4:8]
        # y's sign nearest to q_L (y_i / sign: a quotient is the cheaper symbolic node).
        sign = sm.if_then_else(sm.dot(y, q_L) >= 0.0, 1.0, -1.0)
        rate = (1.0 - a) * self._inv_T_L
        return [rate * (y_i / sign - q_i) for y_i, q_i in zip(y, q_L, strict=True)]

    def _ds_initial_state(self, y, extra) -> list:
        if not self._latched:
            return super()._ds_initial_state(y, extra)
        return list(y)

    def _prediction_rate(self, y_hat, v) -> list:
        w, x, y, z = y_hat
        vx, vy, vz = v
        # 1/2 (0, v) y_hat.
        return [
            -0.5 * (vx * x + vy * y + vz * z),
            0.5 * (vx * w + vy * z - vz * y),
            0.5 * (vy * w + vz * x - vx * z),
            0.5 * (vz * w + vx * y - vy * x),
        ]

    def _prediction_distance(self, y, y_hat):
        return rotation_angle(y_hat, y)
