"""Discrete dynamic movement primitive (DMP) with the extended MP interface.

The paper says several DS models were used for MPs; the interface must not care which. This
is the discrete DMP of Ijspeert et al. (2013): a critically damped spring towards the goal,
driven by a learned forcing term that a canonical phase x fades out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drake_hds.primitives.config import (
    ConstantResponsibility,
    DmpConfig,
    PredictionConfig,
    ResponsibilityConfig,
)
from drake_hds.primitives.movement_primitive import MovementPrimitive

_MIN_AMPLITUDE = 1e-9


def dmp_basis(alpha_x: float, num_basis: int) -> tuple[np.ndarray, np.ndarray]:
    """Centres c_i = exp(-alpha_x i / (N - 1)) and widths h_i of the N basis functions.

    psi_i(x) = exp(-h_i (x - c_i)^2) with h_i = 1 / (c_i - c_{i+1})^2 (the last one copies
    its neighbour), so that neighbouring basis functions cross at about exp(-1/4) of their peak.
    """
    if num_basis < 2:
        raise ValueError(f"num_basis: expected an integer >= 2, got {num_basis!r}")
    c = np.exp(-alpha_x * np.arange(num_basis) / (num_basis - 1))
    dc = np.abs(np.diff(c))
    h = 1.0 / np.append(dc, dc[-1]) ** 2
    return c, h


def _normalized_basis(x: np.ndarray, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """psi_i(x) / sum_j psi_j(x), for x of shape (T,): returns (T, N)."""
    psi = np.exp(-h * (x[:, None] - c) ** 2)
    return psi / psi.sum(axis=1, keepdims=True)


def fit_dmp(
    times: Sequence[float],
    positions,
    *,
    num_basis: int = 30,
    name: str = "dmp",
    alpha_z: float = 25.0,
    beta_z: float = 6.25,
    alpha_x: float = 4.0,
    goal_range: float = 1.0,
    regularization: float = 1e-9,
    prediction: PredictionConfig | None = None,
    responsibility: ResponsibilityConfig | None = None,
) -> DmpConfig:
    """Fits the forcing-term weights to a demonstration, by regularised least squares.

    Args:
        times: (T,) increasing sample times [s]; the duration tau is their span.
        positions: (T,) or (T, n) demonstrated y.
        num_basis: N basis functions per dimension.
        regularization: ridge factor on the weights, relative to the largest diagonal entry.

    Returns:
        A DmpConfig whose goal is the demonstration's last sample.
    """
    t = np.asarray(times, dtype=float)
    y = np.asarray(positions, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or t.size < 3 or not np.all(np.diff(t) > 0):
        raise ValueError(f"times: expected at least 3 increasing sample times, got {t!r}")
    if y.shape[0] != t.size or not np.all(np.isfinite(y)):
        raise ValueError(
            f"positions: expected {t.size} finite samples (one per time), got shape {y.shape}"
        )
    tau = t[-1] - t[0]
    yd = np.gradient(y, t, axis=0, edge_order=2)
    ydd = np.gradient(yd, t, axis=0, edge_order=2)
    y0, g = y[0], y[-1]
    f_target = tau**2 * ydd - alpha_z * (beta_z * (g - y) - tau * yd)  # (T, n)
    c, h = dmp_basis(alpha_x, num_basis)
    x = np.exp(-alpha_x * (t - t[0]) / tau)
    A = _normalized_basis(x, c, h) * x[:, None]  # (T, N)
    AtA = A.T @ A
    AtA += regularization * np.max(np.diag(AtA)) * np.eye(num_basis)
    W = np.linalg.solve(AtA, A.T @ f_target)  # (N, n)
    return DmpConfig(
        name=name,
        goal=g.tolist(),
        duration=float(tau),
        alpha_z=alpha_z,
        beta_z=beta_z,
        alpha_x=alpha_x,
        weights=W.T.tolist(),
        demo_start=y0.tolist(),
        demo_goal=g.tolist(),
        goal_range=goal_range,
        prediction=prediction if prediction is not None else PredictionConfig(),
        responsibility=responsibility if responsibility is not None else ConstantResponsibility(),
    )


class DmpPrimitive(MovementPrimitive):
    """Discrete DMP on task coordinates, gated by the activation a (see :class:`DmpConfig`)::

        tau dz/dt = a [alpha_z (beta_z (y* - y) - z) + f(x)]
        tau dx/dt = -a alpha_x x
        ydot_des  = z / tau
        g         = max(min(1, |y* - y| / goal_range), x)

    y is the *measured* task coordinate, so the DMP keeps the state feedback of Eq. 1: a
    disturbed y pulls the spring, and the MP adapts. The activation gates time: with a = 0
    the phase and the velocity state stand still (z stays 0 before the first activation, so
    the MP commands nothing), with a = 1 it is the standard DMP. The start y0, for the
    amplitude scaling of f, is the y at initialisation. g needs both the phase to have run
    out and y to be at the goal.

    .. pydrake_system::

        name: DmpPrimitive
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

    Continuous state: [y_hat (n); x (1); z (n); y0 (n)] (y0 has zero derivative). The command
    depends on the state only, so it may drive a kinematic plant directly.
    """

    def __init__(self, config: DmpConfig):
        config.validate()
        n = len(config.goal)
        self._tau = float(config.duration)
        self._alpha_z = float(config.alpha_z)
        self._beta_z = float(config.beta_z)
        self._alpha_x = float(config.alpha_x)
        self._W = np.asarray(config.weights, dtype=float)  # (n, N)
        self._c, self._h = dmp_basis(self._alpha_x, self._W.shape[1])
        amplitude = np.asarray(config.demo_goal, float) - np.asarray(config.demo_start, float)
        self._scaled = np.abs(amplitude) > _MIN_AMPLITUDE
        self._inv_amplitude = np.where(self._scaled, 1.0 / np.where(self._scaled, amplitude, 1), 0)
        self._inv_goal_range = 1.0 / float(config.goal_range)
        super().__init__(
            name=config.name,
            goal=config.goal,
            prediction=config.prediction,
            responsibility=config.responsibility,
            ds_initial_state=np.concatenate([[1.0], np.zeros(n), np.zeros(n)]),
            command_uses_task_state=False,
        )

    def forcing(self, x: float, goal: np.ndarray, y0: np.ndarray) -> np.ndarray:
        """f(x) (n,) for phase x, goal y* and start y0."""
        psi = np.exp(-self._h * (x - self._c) ** 2)
        s = np.where(self._scaled, (goal - y0) * self._inv_amplitude, 1.0)
        return (self._W @ psi) / psi.sum() * x * s

    def _calc_ydot_des(self, context, y, xc) -> np.ndarray:
        n = self._n
        return xc[n + 1 : 2 * n + 1] / self._tau

    def _calc_goal_distance(self, context, y, xc) -> float:
        e = self._goal(context) - y
        return max(float(np.sqrt(e @ e)) * self._inv_goal_range, float(xc[self._n]))

    def _calc_ds_derivatives(self, context, y, ydot, xc, a) -> np.ndarray:
        n = self._n
        x = xc[n]
        z = xc[n + 1 : 2 * n + 1]
        y0 = xc[2 * n + 1 :]
        goal = self._goal(context)
        f = self.forcing(x, goal, y0)
        zdot = a * (self._alpha_z * (self._beta_z * (goal - y) - z) + f) / self._tau
        xdot = -a * self._alpha_x * x / self._tau
        return np.concatenate([[xdot], zdot, np.zeros(n)])

    def _initialize_ds_state(self, context, y) -> np.ndarray:
        n = self._n
        return np.concatenate([[1.0], np.zeros(n), y])
