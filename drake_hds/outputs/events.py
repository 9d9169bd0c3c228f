"""Events read off logged signals: activation on/off crossings and the lift time."""

from __future__ import annotations

import numpy as np


def _samples(where: str, t, values) -> tuple[np.ndarray, np.ndarray]:
    """``t`` and ``values`` as float arrays; ValueError unless both are 1-D of one length."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if t.shape != values.shape or t.ndim != 1:
        raise ValueError(f"{where}: expected two equal 1-D arrays, got {t.shape} and "
                         f"{values.shape}")
    return t, values


def crossing_events(t: np.ndarray, values: np.ndarray, threshold: float = 0.5) -> dict:
    """Times at which ``values`` crosses ``threshold`` upwards ("on") and downwards ("off").

    Each event is the time of the first sample on the new side of the threshold, so that an
    event is never reported before the samples show it (a step at t is reported at t).

    Args:
        t: (K,) increasing sample times.
        values: (K,) the signal, e.g. an activation.

    Returns:
        ``{"on": [t, ...], "off": [t, ...]}``.
    """
    t, values = _samples("crossing_events", t, values)
    above = values > threshold
    events = {"on": [], "off": []}
    for k in np.flatnonzero(above[1:] != above[:-1]) + 1:
        events["on" if above[k] else "off"].append(round(float(t[k]), 9))
    return events


def hysteresis_events(t: np.ndarray, values: np.ndarray, on: float = 0.6,
                      off: float = 0.4) -> dict:
    """Times at which ``values`` switches on (rises above ``on`` while off) and off (falls
    below ``off`` while on): chatter between the two levels is no event. A signal that starts
    above ``on`` starts on. Each event is the time of the first sample past its level.

    Returns:
        ``{"on": [t, ...], "off": [t, ...]}``.
    """
    t, values = _samples("hysteresis_events", t, values)
    if not off < on:
        raise ValueError(f"hysteresis_events: expected off < on, got off={off}, on={on}")
    events = {"on": [], "off": []}
    state = bool(values.size and values[0] > on)
    k = 0
    while True:
        rest = values[k:]
        crossed = np.flatnonzero(rest < off if state else rest > on)
        if not crossed.size:
            return events
        k += int(crossed[0])
        state = not state
        events["on" if state else "off"].append(round(float(t[k]), 9))


def first_time_above(t: np.ndarray, values: np.ndarray, level: float) -> float | None:
    """The first sample time at which ``values`` exceeds ``level``, or None if it never does."""
    above = np.flatnonzero(np.asarray(values) > level)
    return float(np.asarray(t)[above[0]]) if above.size else None


def time_above_to_the_end(t: np.ndarray, values: np.ndarray, level: float) -> float | None:
    """The start of the last stretch in which ``values`` stays above ``level`` to the last
    sample (the first sample time after the last one at or below it), or None if the last
    value is not above ``level``."""
    values = np.asarray(values)
    if values.size == 0 or not values[-1] > level:
        return None
    below = np.flatnonzero(values <= level)
    return float(np.asarray(t)[below[-1] + 1 if below.size else 0])

