"""Discrete dynamic movement primitive (DMP) with the extended MP interface.

The paper says several DS models were used for MPs; the interface must not care which. This
is the discrete DMP of Ijspeert et al. (2013): a critically damped spring towards the goal,
driven by a learned forcing term that a canonical phase x fades out.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence

import numpy as np

from drake_hds.primitives import scalar_math as sm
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
        self._scaled = (np.abs(amplitude) > _MIN_AMPLITUDE).tolist()
        self._inv_amplitude = [
            1.0 / a if scaled else 0.0
            for a, scaled in zip(amplitude.tolist(), self._scaled, strict=True)
        ]
        self._inv_goal_range = 1.0 / float(config.goal_range)
        super().__init__(
            name=config.name,
            goal=config.goal,
            prediction=config.prediction,
            responsibility=config.responsibility,
            ds_initial_state=np.concatenate([[1.0], np.zeros(n), np.zeros(n)]),
            command_uses_task_state=False,
        )

    def forcing(self, x, goal, y0) -> list:
        """f(x) (n) for phase x, goal y* (n) and start y0 (n); floats or Expressions."""
        # numpy's object-array loops report floating-point flags that Drake's symbolic code
        # leaves set: spurious warnings, silenced for Expressions only.
        quiet = np.errstate(all="ignore") if sm.is_symbolic(x) else contextlib.nullcontext()
        with quiet:
            psi = sm.exp(-self._h * (x - self._c) ** 2)  # (N,) float or object array
            weighted = (self._W @ psi).tolist()
            total = psi.sum()
        inv_amplitude = self._inv_amplitude
        return [
            weighted[j] / total * x * ((goal[j] - y0[j]) * inv_amplitude[j] if scaled else 1.0)
            for j, scaled in enumerate(self._scaled)
        ]

    def _command(self, goal, y, x) -> list:
        n = self._n
        tau = self._tau
        return [z / tau for z in x[n + 1 : 2 * n + 1]]

    def _raw_goal_distance(self, goal, y, x, extra):
        e = [g - y_i for g, y_i in zip(goal, y, strict=True)]
        return sm.maximum(sm.norm(e) * self._inv_goal_range, x[self._n])

    def _ds_derivatives(self, goal, y, ydot, x, a, extra) -> list:
        n = self._n
        phase = x[n]
        z = x[n + 1 : 2 * n + 1]
        y0 = x[2 * n + 1 :]
        f = self.forcing(phase, goal, y0)
        alpha_z, beta_z, tau = self._alpha_z, self._beta_z, self._tau
        zdot = [
            a * (alpha_z * (beta_z * (goal[j] - y[j]) - z[j]) + f[j]) / tau for j in range(n)
        ]
        xdot = -a * self._alpha_x * phase / tau
        return [xdot, *zdot] + [0.0] * n

    def _ds_initial_state(self, y, extra) -> list:
        return [1.0] + [0.0] * self._n + list(y)
