"""Events read off logged signals: activation on/off crossings and the lift time."""

from __future__ import annotations

import numpy as np


def crossing_events(t: np.ndarray, values: np.ndarray, threshold: float = 0.5) -> dict:
    """Times at which ``values`` crosses ``threshold`` upwards ("on") and downwards ("off").

    Each time is linearly interpolated between the two samples around the crossing.

    Args:
        t: (K,) increasing sample times.
        values: (K,) the signal, e.g. an activation.

    Returns:
        ``{"on": [t, ...], "off": [t, ...]}``.
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if t.shape != values.shape or t.ndim != 1:
        raise ValueError(f"crossing_events: expected two equal 1-D arrays, got {t.shape} and "
                         f"{values.shape}")
    above = values > threshold
    events = {"on": [], "off": []}
    for k in np.flatnonzero(above[1:] != above[:-1]):
        v0, v1 = values[k], values[k + 1]
        alpha = (threshold - v0) / (v1 - v0) if v1 != v0 else 0.0
        time = float(t[k] + alpha * (t[k + 1] - t[k]))
        events["on" if above[k + 1] else "off"].append(time)
    return events


def first_time_above(t: np.ndarray, values: np.ndarray, level: float) -> float | None:
    """The first sample time at which ``values`` exceeds ``level``, or None if it never does."""
    above = np.flatnonzero(np.asarray(values) > level)
    return float(np.asarray(t)[above[0]]) if above.size else None
