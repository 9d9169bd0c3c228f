"""A demonstrated sequence: when each child of a sequence skill is on, and its goal distances.

A demonstration (``DEMO`` of ``drake-hds learn sequence``) is one of three files:

- a **timeline** in YAML (``.yaml``/``.yml``)::

      skill: Frontal            # optional; if given, the skill it demonstrates
      activation_time: 0.0      # when the skill's activation steps from 0 to 1 [s]
      duration: 6.0             # optional; default the last time given + 1 s
      approach_time: 0.3        # optional; see the goal model below
      release_time: 0.25        # optional; see the goal model below
      children:
        Pre-Grasp:     {on: 0.1, goal: 1.4, off: 1.6}
        Fingers-Open:  {on: 0.1, goal: 0.8, off: 2.6}
        ...
        Lift:          {on: 3.0}            # no off: on to the end

  ``on`` and ``off`` are the times at which the child's activation crosses 0.6 upwards and
  0.4 downwards (the levels of the on/off events of ``drake-hds simulate``); ``goal`` is
  when it reaches its goal (default: its ``off``, and for a child on to the end, never);
- the same timeline as **CSV**, a header ``child,on,off,goal`` and one row per child (an
  empty cell: not given; lines starting with ``#`` are comments), with activation time 0;
- a run's **signals.npz** (``drake-hds simulate``): the skill's child activations
  ``<skill>.child_activation``, its activation ``<skill>.activation`` and every child's
  recorded ``<child>.g``, ``.r`` and ``.p``; the events are read from the activations.

**The goal model of a timeline.** A timeline has no physics, so the children's goal
distances are made from it: g of a child is 1 until ``approach_time`` before its ``goal``
time (or until it comes on, if that is later), falls linearly to 0 at its ``goal`` time (as
the project's g = min(1, distance / goal_range) stays 1 until the last stretch of a
movement), stays 0 while it is on, and rises linearly back to 1 over ``release_time`` after
it goes off (its successors move the robot away from its goal: the "active" goal
memory of ``drake-hds analyse skill``). A child whose goal comes after its ``off`` keeps
falling until then. Responsibilities are 1 and prediction errors 0. A signals.npz gives the
recorded g, r, p and activation instead.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from drake_hds._io import write_atomically
from drake_hds.errors import InputError
from drake_hds.outputs.events import hysteresis_events

#: The activation levels of an on and an off event (those of ``drake-hds simulate``).
ON_LEVEL, OFF_LEVEL = 0.6, 0.4

#: The sample step of a timeline's goal distances [s] (and of the fit's rollout).
DEFAULT_STEP = 0.004

#: The keys of a YAML timeline, and of each of its children.
TIMELINE_KEYS = ("skill", "activation_time", "duration", "approach_time", "release_time",
                 "children")
#: The defaults of the goal model [s].
APPROACH_TIME, RELEASE_TIME = 0.3, 0.25
CHILD_KEYS = ("on", "off", "goal")


@dataclass(frozen=True)
class ChildTimes:
    """A child's demonstrated events [s]: ``on``; ``off`` (None: on to the end); ``goal``
    (when its goal is reached; None: not before the end)."""

    on: float
    off: float | None = None
    goal: float | None = None


@dataclass(frozen=True)
class Demonstration:
    """A demonstrated run of a sequence skill, sampled on one time grid.

    Attributes:
        source: the file it was read from.
        skill: the skill it names (None when a timeline does not say).
        children: the skill's children, in neuron order.
        times: child -> its demonstrated events.
        t: (T,) sample times [s], from 0.
        a: (T,) the skill's activation.
        g, r, p: (N, T) each child's goal distance, responsibility and prediction error.
        activation: (N, T) the demonstrated child activations (signals.npz), or None.
        activation_time: when the skill's activation first exceeds 0.5 [s].
    """

    source: str
    skill: str | None
    children: tuple[str, ...]
    times: dict[str, ChildTimes]
    t: np.ndarray
    a: np.ndarray
    g: np.ndarray
    r: np.ndarray
    p: np.ndarray
    activation: np.ndarray | None
    activation_time: float

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def on_order(self) -> list[str]:
        """The children by their on time (ties in neuron order)."""
        return sorted(self.children, key=lambda c: (self.times[c].on,
                                                    self.children.index(c)))

    def on_at_end(self) -> set[str]:
        return {c for c, e in self.times.items() if e.off is None}


class _Loader(yaml.SafeLoader):
    """YAML 1.2's booleans: ``on`` and ``off`` are keys here, not true and false."""


_Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(
    r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))


def _number(where: str, key: str, value, *, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
        value
    ) or value < 0:
        raise InputError(f"{where}: {key}: expected a time >= 0 s, got {value!r}")
    return float(value)


def _check_children(where: str, names: list[str], children: list[str], skill: str) -> None:
    missing = [c for c in children if c not in names]
    extra = [c for c in names if c not in children]
    if missing or extra:
        said = "; ".join(part for part in (
            f"missing {missing}" if missing else "", f"not children of {skill}: {extra}"
            if extra else "") if part)
        raise InputError(f"{where}: children: expected the children of {skill} {children}, "
                         f"got {names} ({said})")


def _child_times(where: str, name: str, entry) -> ChildTimes:
    key = f"children.{name}"
    if not isinstance(entry, dict):
        raise InputError(f"{where}: {key}: expected a mapping with on and optionally off and "
                         f"goal, got {entry!r}")
    for k in entry:
        if k not in CHILD_KEYS:
            raise InputError(f"{where}: {key}.{k}: unknown key (expected one of "
                             f"{list(CHILD_KEYS)})")
    if "on" not in entry:
        raise InputError(f"{where}: {key}.on: expected the time the child comes on [s]")
    on = _number(where, f"{key}.on", entry["on"])
    off = _number(where, f"{key}.off", entry.get("off"), allow_none=True)
    goal = _number(where, f"{key}.goal", entry.get("goal"), allow_none=True)
    if off is not None and off <= on:
        raise InputError(f"{where}: {key}.off: expected a time after on = {on:g} s, got {off:g}")
    if goal is not None and goal < on:
        raise InputError(f"{where}: {key}.goal: expected a time at or after on = {on:g} s, "
                         f"got {goal:g}")
    return ChildTimes(on=on, off=off, goal=goal if goal is not None else off)


def goal_distance(t: np.ndarray, times: ChildTimes, *, approach: float = APPROACH_TIME,
                  release: float = RELEASE_TIME) -> np.ndarray:
    """The goal model of the module docstring: (T,) g of a child with ``times`` on the grid
    ``t`` [s]."""
    g = np.ones_like(t)
    if times.goal is None:
        return g
    span = max(min(times.goal - times.on, approach), 1e-9)
    g = np.clip((times.goal - t) / span, 0.0, 1.0)
    if times.off is not None:
        start = max(times.off, times.goal)
        rise = np.clip((t - start) / max(release, 1e-9), 0.0, 1.0)
        g = np.where(t > start, rise, g)
    return g


def _timeline(where: str, data: dict, children: list[str], skill: str,
              step: float) -> Demonstration:
    for key in data:
        if key not in TIMELINE_KEYS:
            raise InputError(f"{where}: {key}: unknown key (expected one of "
                             f"{list(TIMELINE_KEYS)})")
    named = data.get("skill")
    if named is not None and named != skill:
        raise InputError(f"{where}: skill: the timeline demonstrates {named!r}, not {skill!r}")
    entries = data.get("children")
    if not isinstance(entries, dict) or not entries:
        raise InputError(f"{where}: children: expected a mapping of each child of {skill} to "
                         f"its times {{on, off, goal}}, got {entries!r}")
    _check_children(where, [str(c) for c in entries], children, skill)
    times = {c: _child_times(where, c, entries[c]) for c in children}
    t_activation = _number(where, "activation_time", data.get("activation_time", 0.0))
    release = _number(where, "release_time", data.get("release_time", RELEASE_TIME))
    approach = _number(where, "approach_time", data.get("approach_time", APPROACH_TIME))
    last = max(v for e in times.values() for v in (e.on, e.off, e.goal) if v is not None)
    duration = _number(where, "duration", data.get("duration", last + 1.0))
    if duration <= last:
        raise InputError(f"{where}: duration: expected more than the last time given, "
                         f"{last:g} s, got {duration:g}")
    for c, e in times.items():
        if e.on < t_activation:
            raise InputError(f"{where}: children.{c}.on: expected a time at or after "
                             f"activation_time = {t_activation:g} s, got {e.on:g}")
    t = np.arange(0.0, duration + 0.5 * step, step)
    n = len(children)
    return Demonstration(
        source=where, skill=named, children=tuple(children), times=times, t=t,
        a=(t >= t_activation).astype(float),
        g=np.array([goal_distance(t, times[c], approach=approach, release=release)
                    for c in children]),
        r=np.ones((n, t.size)), p=np.zeros((n, t.size)), activation=None,
        activation_time=t_activation,
    )


def _read_csv(where: str, text: str) -> dict:
    rows = [line for line in text.splitlines() if line.strip() and not line.lstrip(
        ).startswith("#")]
    reader = csv.reader(rows)
    header = [h.strip() for h in next(reader, [])]
    if header[:1] != ["child"] or any(h not in CHILD_KEYS for h in header[1:]) or (
        "on" not in header
    ):
        raise InputError(f"{where}: line 1: expected the header child,on,off,goal (off and "
                         f"goal optional), got {','.join(header)!r}")
    children: dict = {}
    for k, row in enumerate(reader, start=2):
        if len(row) != len(header):
            raise InputError(f"{where}: row {k}: expected {len(header)} cells "
                             f"({','.join(header)}), got {len(row)}")
        name = row[0].strip()
        entry = {}
        for key, cell in zip(header[1:], row[1:], strict=True):
            cell = cell.strip()
            if not cell:
                continue
            try:
                entry[key] = float(cell)
            except ValueError:
                raise InputError(f"{where}: row {k}: {key}: expected a time [s], got "
                                 f"{cell!r}") from None
        if name in children:
            raise InputError(f"{where}: row {k}: child {name!r} is given twice")
        children[name] = entry
    return {"children": children}


def _signals(where: str, path: Path, children: list[str], skill: str) -> Demonstration:
    try:
        data = np.load(path)
    except (OSError, ValueError) as e:
        raise InputError(f"{where}: cannot read the signals ({e})") from None
    key = f"{skill}.child_activation"
    if key not in data.files:
        raised = sorted(k.removesuffix(".child_activation") for k in data.files
                        if k.endswith(".child_activation"))
        raise InputError(f"{where}: {key}: expected the signals of skill {skill} (the run "
                         f"logged the skills {raised})")
    t = np.asarray(data["t"], dtype=float)
    activation = np.asarray(data[key], dtype=float)
    if activation.shape != (len(children), t.size):
        raise InputError(f"{where}: {key}: expected {len(children)} rows, one per child of "
                         f"{skill} {children}, got shape {activation.shape}")
    for c in children:
        for s in ("g", "r", "p"):
            if f"{c}.{s}" not in data.files:
                raise InputError(f"{where}: {c}.{s}: expected the recorded signal of the child "
                                 f"{c} of {skill}")
    if not (np.all(np.isfinite(activation)) and t.size >= 3):
        raise InputError(f"{where}: {key}: expected finite samples (a run that diverged "
                         f"cannot be imitated)")
    a = np.asarray(data[f"{skill}.activation"], dtype=float)
    times = {}
    for c, row in zip(children, activation, strict=True):
        events = hysteresis_events(t, row, on=ON_LEVEL, off=OFF_LEVEL)
        if not events["on"]:
            raise InputError(f"{where}: {key}: the child {c} never comes on (above "
                             f"{ON_LEVEL}); a sequence is learned from a run of every child")
        on = events["on"][0]
        off = next((x for x in events["off"] if x > on), None)
        times[c] = ChildTimes(on=on, off=off, goal=None)
    above = np.flatnonzero(a > 0.5)
    grid = t - t[0]
    return Demonstration(
        source=where, skill=skill, children=tuple(children),
        times={c: ChildTimes(e.on - t[0], None if e.off is None else e.off - t[0])
               for c, e in times.items()},
        t=grid, a=a,
        g=np.array([data[f"{c}.g"] for c in children], dtype=float),
        r=np.array([data[f"{c}.r"] for c in children], dtype=float),
        p=np.array([data[f"{c}.p"] for c in children], dtype=float),
        activation=activation, activation_time=float(grid[above[0]]) if above.size else 0.0,
    )


def load_demonstration(path: str | Path, children: list[str], *, skill: str,
                       step: float = DEFAULT_STEP) -> Demonstration:
    """Reads a demonstration of the sequence skill ``skill`` (see the module docstring).

    Args:
        path: a ``.yaml``/``.yml`` or ``.csv`` timeline, or a run's ``.npz`` signals.
        children: the skill's children, in neuron order (the spec's).
        step: the sample step of a timeline [s].

    Raises:
        InputError: one line naming the file, the key and what was expected: children that
            are not the skill's, a child that never comes on, times out of order, a
            malformed file.
    """
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise InputError(f"{where}: expected a demonstration file (.yaml, .csv or "
                         f"signals .npz), found none")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _signals(where, path, children, skill)
    if suffix not in (".yaml", ".yml", ".csv"):
        raise InputError(f"{where}: expected a .yaml or .csv timeline or a signals .npz, got "
                         f"a {suffix or 'file without extension'}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{where}: cannot read the timeline ({e})") from None
    if suffix == ".csv":
        data = _read_csv(where, text)
    else:
        try:
            data = yaml.load(text, Loader=_Loader)  # noqa: S506 (a safe loader)
        except yaml.YAMLError as e:
            first = str(e).strip().splitlines()[0]
            raise InputError(f"{where}: not valid YAML ({first})") from None
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected a mapping with the keys "
                             f"{list(TIMELINE_KEYS)}, got {str(data)[:40]!r}")
    return _timeline(where, data, list(children), skill, step)


def write_timeline(path: str | Path, demo_times: dict[str, ChildTimes], *, skill: str,
                   activation_time: float = 0.0, duration: float | None = None) -> None:
    """Writes a YAML timeline (the format :func:`load_demonstration` reads)."""
    lines = [f"skill: {skill}", f"activation_time: {activation_time!r}"]
    if duration is not None:
        lines.append(f"duration: {float(duration)!r}")
    lines.append("children:")
    for child, e in demo_times.items():
        parts = [f"on: {e.on:.4f}"]
        if e.goal is not None:
            parts.append(f"goal: {e.goal:.4f}")
        if e.off is not None:
            parts.append(f"off: {e.off:.4f}")
        lines.append(f"  {child}: {{{', '.join(parts)}}}")
    text = "\n".join(lines) + "\n"
    write_atomically(Path(path), lambda tmp: tmp.write_text(text))


__all__ = [
    "APPROACH_TIME",
    "CHILD_KEYS",
    "ChildTimes",
    "DEFAULT_STEP",
    "Demonstration",
    "OFF_LEVEL",
    "ON_LEVEL",
    "RELEASE_TIME",
    "TIMELINE_KEYS",
    "goal_distance",
    "load_demonstration",
    "write_timeline",
]
