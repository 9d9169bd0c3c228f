"""Counting and timing the Python callbacks of the project's LeafSystems.

Every LeafSystem of the project declares its calc, update and derivative callbacks through
:func:`callback`. Outside a :func:`counting` block that returns the callback itself (no cost);
for systems *constructed* inside one, it returns a wrapper that counts the calls and their
exclusive wall time (the time spent in the callback minus the time in the callbacks it set
off, e.g. the output of another system that an input port evaluation computed)::

    with counting() as counts:
        diagram = build()          # systems built here are counted
    simulator.AdvanceTo(1.0)
    counts.table()                 # per kind of system and callback: calls, seconds

A callback set off inside a callback of a *scope* kind (by default ``Predictor``: its
look-ahead runs a copy of the hierarchy) is recorded under ``"<scope>/<kind>"``, so that the
live run's systems and the look-ahead's copies of them are told apart.

``drake-hds bench`` and the test that checks one output pass per step use it.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

_ACTIVE: CallbackCounts | None = None


@dataclass
class CallbackCounts:
    """Calls and exclusive seconds per (system kind, system name, callback label)."""

    records: dict[tuple[str, str, str], list] = field(default_factory=dict)
    scopes: frozenset[str] = frozenset({"Predictor"})
    _stack: list[list] = field(default_factory=list)

    def _wrap(self, system, label: str, fn: Callable) -> Callable:
        # The record is found at the first call in each scope: a system is usually named after
        # its callbacks are declared.
        # A TemplateSystem's instantiation is named "<Template>_𝓣float𝓤": its template's name.
        kind = type(system).__name__.split("_𝓣")[0].split("_[")[0]
        opens_scope = kind in self.scopes
        found: dict[str, list] = {}
        stack = self._stack
        clock = time.perf_counter

        def counted(*args):
            scope = stack[-1][2] if stack else ""
            record = found.get(scope)
            if record is None:
                key = (f"{scope}/{kind}" if scope else kind, system.get_name(), label)
                record = found[scope] = self.records.setdefault(key, [0, 0.0])
            # start, time of nested callbacks, scope of nested callbacks
            frame = [clock(), 0.0, kind if opens_scope and not scope else scope]
            stack.append(frame)
            try:
                return fn(*args)
            finally:
                stack.pop()
                elapsed = clock() - frame[0]
                record[0] += 1
                record[1] += elapsed - frame[1]
                if stack:
                    stack[-1][1] += elapsed

        return counted

    def reset(self) -> None:
        """Sets every count and time to 0 (the callbacks stay counted)."""
        for record in self.records.values():
            record[0], record[1] = 0, 0.0

    def calls(self, *, kind: str | None = None, name: str | None = None,
              label: str | None = None) -> int:
        """The calls of the callbacks that match every given key."""
        return sum(r[0] for (k, n, lab), r in self.records.items()
                   if (kind is None or k == kind) and (name is None or n == name)
                   and (label is None or lab == label))

    def by_system(self) -> dict[tuple[str, str], dict[str, int]]:
        """(kind, name) -> {label: calls}."""
        result: dict[tuple[str, str], dict[str, int]] = {}
        for (kind, name, label), (calls, _) in self.records.items():
            result.setdefault((kind, name), {})[label] = calls
        return result

    def table(self, steps: int = 1) -> dict[str, dict[str, float]]:
        """Per kind of system: ``calls`` and exclusive ``us`` per step (``steps`` steps)."""
        result: dict[str, dict[str, float]] = {}
        for (kind, _, _), (calls, seconds) in self.records.items():
            row = result.setdefault(kind, {"calls": 0.0, "us": 0.0})
            row["calls"] += calls / steps
            row["us"] += 1e6 * seconds / steps
        return dict(sorted(result.items(), key=lambda item: -item[1]["us"]))


@contextlib.contextmanager
def counting() -> Iterator[CallbackCounts]:
    """Counts the callbacks of the systems constructed inside the block (see the module
    docstring); the counts go on after the block, for as long as the systems run."""
    global _ACTIVE
    previous, _ACTIVE = _ACTIVE, CallbackCounts()
    try:
        yield _ACTIVE
    finally:
        _ACTIVE = previous


def callback(system, label: str, fn: Callable) -> Callable:
    """``fn``, or inside :func:`counting` a counting wrapper of it, for the callback ``label``
    of ``system`` (its kind is its class name, its name the system's name at the first
    call)."""
    if _ACTIVE is None:
        return fn
    return _ACTIVE._wrap(system, label, fn)


__all__ = ["CallbackCounts", "callback", "counting"]
