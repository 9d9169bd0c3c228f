"""Linear attractor with velocity saturation: the MPs of the paper's experiments (Section IV)."""

from __future__ import annotations

import numpy as np

from drake_hds.primitives.config import LinearAttractorConfig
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
        super().__init__(
            name=config.name,
            goal=config.goal,
            prediction=config.prediction,
            responsibility=config.responsibility,
            **kwargs,
        )

    def _calc_ydot_des(self, context, y, xc) -> np.ndarray:
        v = self._K * (self._goal(context) - y)
        speed = float(np.sqrt(v @ v))
        if speed > self._v_max:
            v *= self._v_max / speed
        return v

    def _calc_goal_distance(self, context, y, xc) -> float:
        e = self._goal(context) - y
        return float(np.sqrt(e @ e)) * self._inv_goal_range
