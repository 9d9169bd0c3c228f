"""Metrics of a run, from its logged signals: what ``summary.json`` reports.

Every function here reads arrays against time (the logged activations, goal distances and the
object's height) and nothing of Drake, so the scenario runner, sweeps and other coordinators
compute their numbers the same way.

The thresholds (module constants) are those of the summary's documentation.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from drake_hds.outputs.events import first_time_above, hysteresis_events, time_above_to_the_end

#: A book whose lowest point is this far above the table has been lifted (lift_time).
LIFT_HEIGHT = 0.01
#: A book whose lowest point is this far below the table top has left the table (left_table):
#: it fell over the edge (tipping over on the table lowers no point below the top).
LEFT_TABLE_DEPTH = 0.05
#: success: the book is at least this high at the end ...
SUCCESS_HEIGHT = 0.10
#: ... and touched by at least this many fingers, each with at least CONTACT_FORCE newtons.
SUCCESS_FINGERS = 2
CONTACT_FORCE = 0.1
#: A sequence skill has completed when its goal distance is below this at the end (its last
#: primitive within a fifth of its range of the goal: under load an attractor stops short).
SKILL_DONE_GOAL_DISTANCE = 0.2
#: An activation above this is "on" (reaction_time, a completed skill, disturbance triggers).
ON_LEVEL = 0.5
#: The on/off events of an activation: on when it rises above EVENT_ON while off, off when it
#: falls below EVENT_OFF while on, so that chatter around ON_LEVEL is no event.
EVENT_ON = 0.6
EVENT_OFF = 0.4
#: max_torque_jump looks this far [s] before and after each on/off event.
SWITCH_WINDOW = 0.1


def rounded_time(t: float | None) -> float | None:
    """An event time without float noise: sample times rounded to 1 ns (None stays None)."""
    return None if t is None else round(float(t), 9)


def activation_events(
    t: np.ndarray, activations: Mapping[str, np.ndarray]
) -> dict[str, dict[str, list[float]]]:
    """name -> {"on": [...], "off": [...]}: each activation's switches, on above EVENT_ON and
    off below EVENT_OFF (:func:`~drake_hds.outputs.events.hysteresis_events`)."""
    return {name: hysteresis_events(t, a, EVENT_ON, EVENT_OFF)
            for name, a in activations.items()}


#: stalled: this long [s] at the end of a run without progress, where progress is an on/off
#: event of any activation or an active primitive's goal distance falling by STALL_PROGRESS.
STALL_TIME = 2.0
STALL_PROGRESS = 0.05

#: The values of a run's ``outcome``, in the order :func:`outcome` decides them.
OUTCOMES: tuple[str, ...] = ("diverged", "left_table", "lifted", "dropped", "out_of_reach",
                             "stalled", "not_finished")


def outcome(*, diverged: bool, success: bool, left_table: float | None, dropped: bool,
            out_of_reach: bool = False, stalled: bool = False) -> str:
    """How the run ended, in one word, the first that holds: ``"diverged"`` (it stopped with
    an error), ``"left_table"`` (the object fell off the table), ``"lifted"`` (success: held
    up at the end), ``"dropped"`` (lifted and fallen back), ``"out_of_reach"`` (no skill on
    at the end and the object beyond the arm's reach), ``"stalled"`` (no progress for the
    last STALL_TIME, :func:`stalled`), else ``"not_finished"`` (still progressing when the
    run ended)."""
    if diverged:
        return "diverged"
    if left_table is not None:
        return "left_table"
    if success:
        return "lifted"
    if dropped:
        return "dropped"
    if out_of_reach:
        return "out_of_reach"
    return "stalled" if stalled else "not_finished"


def last_progress(
    t: np.ndarray,
    events: Mapping[str, Mapping[str, Sequence[float]]],
    primitives: Mapping[str, tuple[np.ndarray, np.ndarray]],
) -> float | None:
    """The last time [s] that the hierarchy made progress: the last on/off event, or the last
    sample at which an active primitive (activation above ON_LEVEL) had come STALL_PROGRESS
    nearer its goal than at any earlier active sample since it was last at least that far
    (a running maximum of its goal distance, reset by that much progress). None if it never
    did.

    Args:
        t: (N,) sample times.
        events: :func:`activation_events` of the run.
        primitives: name -> (activation (N,), goal distance (N,)) of each primitive.
    """
    times = [x for e in events.values() for x in (*e["on"], *e["off"])]
    for activation, g in primitives.values():
        top = None
        for i in np.flatnonzero(np.asarray(activation) > ON_LEVEL):
            gi = float(g[i])
            if top is None or gi > top:
                top = gi
            elif top - gi >= STALL_PROGRESS:
                times.append(float(t[i]))
                top = gi
    return rounded_time(max(times)) if times else None


def stalled(t: np.ndarray, events, primitives, *, start: float = 0.0) -> bool:
    """Whether the run made no progress (:func:`last_progress`) in its last STALL_TIME,
    counting from ``start`` (the root's activation time) for a run that made none at all;
    False for a run shorter than that."""
    end = float(t[-1])
    if end - start < STALL_TIME:
        return False
    last = last_progress(t, events, primitives)
    return end - (start if last is None else max(last, start)) >= STALL_TIME


def completed_skill(
    candidates: Iterable[str],
    activation_at_end: Mapping[str, float],
    goal_distance_at_end: Mapping[str, float],
) -> str | None:
    """The sequence skill that completed: at the end its activation is above ON_LEVEL and its
    goal distance below SKILL_DONE_GOAL_DISTANCE; the most active one if several, else None."""
    done = [
        (activation_at_end[name], name)
        for name in candidates
        if activation_at_end[name] > ON_LEVEL
        and goal_distance_at_end[name] < SKILL_DONE_GOAL_DISTANCE
    ]
    return max(done)[1] if done else None


#: An object is held while the fingers carry at least this share of its weight (held load).
HELD_LOAD_FRACTION = 0.5


def lift_time(t: np.ndarray, height: np.ndarray, held_load: np.ndarray | None = None,
              weight: float | None = None) -> float | None:
    """When the object was lifted: from then to the end its lowest point stayed above
    LIFT_HEIGHT and, given its ``held_load`` [N] (the fingers' upward force on it) and
    ``weight`` [N], the fingers carried at least HELD_LOAD_FRACTION of its weight; None if it
    is not lifted at the end (a book that tips over and bounces, that is lifted and dropped,
    or that a push throws up, is not lifted)."""
    height = np.asarray(height, dtype=float)
    if held_load is not None:
        if weight is None or not weight > 0:
            raise ValueError(f"lift_time: weight: expected a weight > 0 with held_load, "
                             f"got {weight!r}")
        held = np.asarray(held_load, dtype=float) >= HELD_LOAD_FRACTION * weight
        height = np.where(held, height, -np.inf)
    return rounded_time(time_above_to_the_end(t, height, LIFT_HEIGHT))


def left_table_time(t: np.ndarray, height: np.ndarray) -> float | None:
    """The first time the object's lowest point was LEFT_TABLE_DEPTH below the table top."""
    return rounded_time(first_time_above(t, -np.asarray(height), LEFT_TABLE_DEPTH))


def dropped(t: np.ndarray, height: np.ndarray) -> bool:
    """The object was lifted above SUCCESS_HEIGHT and later came back below LIFT_HEIGHT (it
    left the hand after the lift)."""
    height = np.asarray(height)
    up = np.flatnonzero(height >= SUCCESS_HEIGHT)
    return bool(up.size and np.any(height[up[0]:] < LIFT_HEIGHT))


#: reaction_time: an activation that differs from the undisturbed reference run's by more
#: than this is the hierarchy answering the disturbance.
REACTION_CHANGE = 0.25
#: ... and more than a shift of the reference by up to this much [s] explains: a switch that
#: comes 10 ms earlier or later differs by up to 1 while it happens, and is no reaction.
REACTION_SHIFT = 0.05
#: How long after the disturbance [s] the reference run goes on (scenario.run_scenario).
REACTION_WINDOW = 2.0


def reaction_time(
    t: np.ndarray, activations: Mapping[str, np.ndarray], disturbance_time: float | None,
    reference: Mapping[str, np.ndarray] | None = None,
) -> float | None:
    """From the disturbance to the first change in the hierarchy's activations that the
    disturbance caused; None without a disturbance or without such a change.

    With ``reference`` (the same activations of the run without its disturbances, on the
    same sample times from the start, possibly fewer): the first sample from the disturbance
    on at which any activation lies more than REACTION_CHANGE outside the range of the
    reference's within REACTION_SHIFT of that time (so that the same switch a little earlier
    or later is no change), within the reference's samples. Without: the first rise through
    ON_LEVEL of an activation that was below it when the disturbance began (a new skill, or an
    earlier stage re-entered), which also counts a rise that the undisturbed run has too.
    """
    if disturbance_time is None:
        return None
    t = np.asarray(t)
    k = int(np.searchsorted(t, disturbance_time))
    if k >= t.size:
        return None
    if reference is not None:
        first = None
        dt = float(np.mean(np.diff(t))) if t.size > 1 else 1.0
        w = max(0, int(round(REACTION_SHIFT / dt)))
        for name, a in activations.items():
            if name not in reference:
                continue
            a, r = np.asarray(a, dtype=float), np.asarray(reference[name], dtype=float)
            n = min(a.size, r.size)
            if n <= k:
                continue
            padded = np.pad(r[:n], w, mode="edge")
            window = np.lib.stride_tricks.sliding_window_view(padded, 2 * w + 1)
            low, high = window.min(axis=1), window.max(axis=1)
            outside = (a[:n] < low - REACTION_CHANGE) | (a[:n] > high + REACTION_CHANGE)
            changed = np.flatnonzero(outside[k:])
            if changed.size:
                first = int(changed[0]) if first is None else min(first, int(changed[0]))
        return None if first is None else rounded_time(float(t[k + first]) - disturbance_time)
    first = None
    for a in activations.values():
        a = np.asarray(a)
        if a[k] >= ON_LEVEL:
            continue
        above = np.flatnonzero(a[k:] >= ON_LEVEL)
        if above.size:
            rise = float(t[k + above[0]])
            first = rise if first is None else min(first, rise)
    return None if first is None else rounded_time(first - disturbance_time)


def regrasp_count(
    events: Mapping[str, Mapping[str, Sequence[float]]], grasping: Iterable[str]
) -> int:
    """Grasp episodes after the first: the "on" events of the ``grasping`` primitives (those
    that close the hand on the object), all together, less one; 0 without any. A sequence
    that loses the object and closes the hand on it again, or a skill that takes over and
    grasps it, adds one; a stage re-entered without a new grasp adds none."""
    episodes = sum(len(events[name]["on"]) for name in grasping if name in events)
    return max(0, episodes - 1)


def reentry_count(
    events: Mapping[str, Mapping[str, Sequence[float]]], sequences: Mapping[str, Sequence[str]]
) -> int:
    """How often a sequence re-entered an earlier stage: the second and later "on" events of
    a child that come after a sibling in the same sequence skill had first come on later than
    the child's own first "on" (the sequence had moved past the child, then came back to it).
    The order is the order of the events, not of the skill's children list. Every on event
    counts once, even if it re-enters several skills' sequences."""
    re_entries: set[tuple[str, float]] = set()
    for children in sequences.values():
        first = {c: events[c]["on"][0] for c in children if events[c]["on"]}
        for child, t0 in first.items():
            later = [t for c, t in first.items() if c != child and t > t0]
            re_entries.update(
                (child, t) for t in events[child]["on"][1:] if any(t_l < t for t_l in later)
            )
    return len(re_entries)


def max_torque_jump(
    t: np.ndarray, torques: np.ndarray, switch_times: Iterable[float],
    window: float = SWITCH_WINDOW,
) -> float | None:
    """The largest change of any joint torque from one control step to the next within
    ``window`` of a switch (an on or off event of a primitive or skill) [N m]; None without a
    switch or samples there.

    ``torques`` (n, K) are the joint torques sampled at every control step ``t`` (K,). A
    coordinator that switches a primitive on at once steps the commanded torques there; one
    that blends its activations spreads the change over the blend.
    """
    t = np.asarray(t, dtype=float)
    torques = np.asarray(torques, dtype=float)
    if t.size < 2:
        return None
    # The change between samples k and k + 1, stamped at its later sample.
    jumps = np.max(np.abs(np.diff(torques, axis=1)), axis=0)
    mid = t[1:]
    largest = None
    for s in switch_times:
        near = jumps[np.abs(mid - s) <= window]
        if near.size:
            value = float(near.max())
            largest = value if largest is None else max(largest, value)
    return largest


def rms_jerk(t: np.ndarray, velocity: np.ndarray, start: float = 0.0) -> float | None:
    """The root mean square of the jerk |d^2 v / dt^2| of a point whose velocity ``velocity``
    (3, K) is sampled at the uniformly spaced times ``t`` (K,), over the samples from
    ``start`` on [m/s^3]; None with fewer than three such samples. Central second
    differences of the velocity (not third differences of the position, which amplify the
    sampling noise more)."""
    t = np.asarray(t, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    keep = t >= start
    t, velocity = t[keep], velocity[:, keep]
    if t.size < 3:
        return None
    dt = float(np.mean(np.diff(t)))
    jerk = (velocity[:, 2:] - 2.0 * velocity[:, 1:-1] + velocity[:, :-2]) / dt**2
    return float(np.sqrt(np.mean(np.sum(jerk**2, axis=0))))


def event_times(events: Mapping[str, Mapping[str, Sequence[float]]]) -> list[float]:
    """Every on and off time of ``events`` (activation_events' result), sorted."""
    return sorted(t for e in events.values() for t in (*e["on"], *e["off"]))


__all__ = [
    "CONTACT_FORCE",
    "LEFT_TABLE_DEPTH",
    "LIFT_HEIGHT",
    "EVENT_OFF",
    "EVENT_ON",
    "ON_LEVEL",
    "REACTION_CHANGE",
    "REACTION_SHIFT",
    "REACTION_WINDOW",
    "SKILL_DONE_GOAL_DISTANCE",
    "SUCCESS_FINGERS",
    "SUCCESS_HEIGHT",
    "SWITCH_WINDOW",
    "activation_events",
    "completed_skill",
    "dropped",
    "event_times",
    "left_table_time",
    "lift_time",
    "max_torque_jump",
    "reaction_time",
    "reentry_count",
    "regrasp_count",
    "rms_jerk",
    "rounded_time",
]
