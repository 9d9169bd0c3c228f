"""Responsibility models: smooth maps from a situation vector s to r in [0, 1].

Each config of :mod:`drake_hds.primitives.config` gets an evaluator here. The evaluator is
generic in the scalar type (see :mod:`drake_hds.primitives.scalar_math`): called with a
sequence of floats it returns a float, with Expressions an Expression, so that the
LeafSystem and the symbolic system evaluate the same equations. The constants are kept as
Python floats, and the sums are written out in scalars (s has a few elements).
"""

from __future__ import annotations

from drake_hds.primitives import scalar_math as sm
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
            self._centers = [[float(c) for c in row] for row in config.centers]  # (K, m)
            self._inv_widths = [[1.0 / float(w) for w in row] for row in config.widths]
            k = len(self._centers)
            self._weights = [float(w) for w in config.weights] if config.weights else [1.0] * k
            self._eval = self._gaussian_mixture
        elif isinstance(config, SigmoidResponsibility):
            self._direction = [float(d) for d in config.direction]
            self._threshold = float(config.threshold)
            self._steepness = float(config.steepness)
            self._eval = self._sigmoid
        else:  # pragma: no cover - validate() rejects other types first.
            raise ValueError(f"responsibility: unknown model {config!r}")

    @property
    def needs_situation_input(self) -> bool:
        """True if r reads the ``situation`` input port."""
        return self.source == "situation" and self.situation_size > 0

    @property
    def reads_input(self) -> bool:
        """True if r depends on s at all (False for a constant)."""
        return self.situation_size > 0

    def __call__(self, s):
        """r(s) for a sequence s (floats or Expressions; ignored by a constant model)."""
        return self._eval(s)

    def _constant(self, s):
        return self._value

    def _gaussian_mixture(self, s):
        s = sm.as_list(s)
        r = 0.0
        for center, inv_width, weight in zip(
            self._centers, self._inv_widths, self._weights, strict=True
        ):
            q = 0.0
            for s_d, c_d, w_d in zip(s, center, inv_width, strict=True):
                d = (s_d - c_d) * w_d
                q = q + d * d
            r = r + weight * sm.exp(-0.5 * q)
        return sm.minimum(1.0, r)

    def _sigmoid(self, s):
        z = self._steepness * (sm.dot(self._direction, sm.as_list(s)) - self._threshold)
        # The logistic function written so that exp never overflows: with e = exp(-|z|),
        # r = 1 / (1 + e) for z >= 0 and e / (1 + e) for z < 0.
        e = sm.exp(-abs(z))
        return sm.if_then_else(z >= 0.0, 1.0 / (1.0 + e), e / (1.0 + e))
