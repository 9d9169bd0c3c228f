"""Responsibility models: smooth maps from a situation vector s to r in [0, 1].

Each config of :mod:`drake_hds.primitives.config` gets an evaluator here. The evaluators
precompute their numpy arrays once, so that the per-call cost in a calc callback is a few
vector operations.
"""

from __future__ import annotations

import numpy as np

from drake_hds.primitives.config import (
    ConstantResponsibility,
    GaussianMixtureResponsibility,
    ResponsibilityConfig,
    SigmoidResponsibility,
)


class ResponsibilityModel:
    """Evaluates r(s) for one responsibility config. Call :meth:`__call__` with s (m,)."""

    def __init__(self, config: ResponsibilityConfig):
        config.validate()
        self.source = getattr(config, "source", "situation")
        self.situation_size = config.situation_size()
        if isinstance(config, ConstantResponsibility):
            self._value = float(config.value)
            self._eval = self._constant
        elif isinstance(config, GaussianMixtureResponsibility):
            self._centers = np.asarray(config.centers, dtype=float)  # (K, m)
            self._inv_widths = 1.0 / np.asarray(config.widths, dtype=float)  # (K, m)
            k = self._centers.shape[0]
            self._weights = (
                np.asarray(config.weights, dtype=float) if config.weights else np.ones(k)
            )
            self._eval = self._gaussian_mixture
        elif isinstance(config, SigmoidResponsibility):
            self._direction = np.asarray(config.direction, dtype=float)
            self._threshold = float(config.threshold)
            self._steepness = float(config.steepness)
            self._eval = self._sigmoid
        else:  # pragma: no cover - validate() rejects other types first.
            raise ValueError(f"responsibility: unknown model {config!r}")

    @property
    def needs_situation_input(self) -> bool:
        """True if r reads the ``situation`` input port."""
        return self.source == "situation" and self.situation_size > 0

    def __call__(self, s: np.ndarray) -> float:
        return self._eval(s)

    def _constant(self, s: np.ndarray) -> float:
        return self._value

    def _gaussian_mixture(self, s: np.ndarray) -> float:
        d = (s - self._centers) * self._inv_widths
        r = float(self._weights @ np.exp(-0.5 * np.einsum("ij,ij->i", d, d)))
        return min(1.0, r)

    def _sigmoid(self, s: np.ndarray) -> float:
        z = self._steepness * (float(self._direction @ s) - self._threshold)
        # Written so that exp never overflows.
        if z >= 0.0:
            return 1.0 / (1.0 + np.exp(-z))
        e = np.exp(z)
        return e / (1.0 + e)
