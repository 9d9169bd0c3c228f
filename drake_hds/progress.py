"""The one progress display of the long jobs (``simulate``, ``bench``, ``sweep``) on stderr.

On a terminal a job shows one line, rewritten in place; elsewhere (a log, a pipe) it appends a
line at the points that matter (a tenth of a run, a finished trial), so a log stays short.
:class:`StatusLine` is that choice, :class:`ProgressBar` the bar of a run in simulated time
(``simulate``, ``bench``'s recording run); ``sweep`` counts its trials into a
:class:`StatusLine` (:class:`drake_hds.sweep.runner.SweepProgress`).

It lives on the bottom floor, beside :mod:`drake_hds.errors`, and not in :mod:`drake_hds.cli`,
because the library's own run functions draw it (``run_scenario(progress=True)``,
``run_bench(progress=True)``, ``run_sweep(progress=True)``), and they sit below the command
line.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class StatusLine:
    """Where a job's progress goes: ``stream`` (default stderr); ``tty`` whether it is a
    terminal, on which :meth:`show` rewrites one line, where elsewhere it appends one."""

    def __init__(self, stream: TextIO | None = None):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def show(self, text: str, *, width: int = 0) -> None:
        """On a terminal ``text`` replaces the line (padded to ``width`` characters, which
        clears a longer one before it); elsewhere it is a line of its own."""
        self.stream.write(f"\r{text:<{width}}" if self.tty else text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Ends the rewritten line on a terminal; nothing elsewhere."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


class ProgressBar:
    """Progress of a run of ``total`` simulated seconds: on a terminal a one-line bar with the
    real-time factor (redrawn at most every 0.05 s of simulated time); elsewhere a line at each
    tenth of the run. :meth:`update` is called after every plant step and does nothing but a
    comparison until there is news."""

    def __init__(self, total: float, *, stream: TextIO | None = None, width: int = 30,
                 label: str = "simulate"):
        self._total = total
        self._line = StatusLine(stream)
        self._tty = self._line.tty
        self._width = width
        self._label = label
        self._start = time.perf_counter()
        self._last = -1.0
        self._tenths = 0

    def update(self, t: float) -> None:
        if not self._tty:
            tenths = int(10 * min(t / self._total, 1.0) + 1e-9)
            if tenths > self._tenths:
                self._tenths = tenths
                self._line.show(f"{self._label}: {10 * tenths}% ({t:.2f} of "
                                f"{self._total:.2f} s simulated, real-time factor "
                                f"{self._rate(t):.2f})")
            return
        if t - self._last < 0.05 and t < self._total:
            return
        self._last = t
        rate = self._rate(t)
        filled = int(self._width * min(t / self._total, 1.0))
        self._line.show(
            f"[{'#' * filled}{'.' * (self._width - filled)}] {t:6.2f}/{self._total:.2f} s"
            f"  real-time factor {rate:5.2f}"
        )

    def _rate(self, t: float) -> float:
        wall = time.perf_counter() - self._start
        return t / wall if wall > 0 else 0.0

    def close(self) -> None:
        self._line.close()
