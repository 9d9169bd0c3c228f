"""Fitting a discrete dynamic movement primitive (DMP) to a demonstration.

The paper says several DS models were used for MPs; the interface must not care which. The
discrete DMP of Ijspeert et al. (2013) is a critically damped spring towards the goal, driven
by a learned forcing term that a canonical phase x fades out; its equations are
:class:`~drake_hds.primitives.laws.DmpLaw`, its system
:func:`~drake_hds.primitives.DmpPrimitive`. :func:`fit_dmp` fits the forcing term's weights.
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
from drake_hds.primitives.laws import dmp_basis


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
