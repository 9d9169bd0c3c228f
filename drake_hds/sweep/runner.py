"""Running a sweep's trials on Dask distributed.

1. The cluster: a ``LocalCluster`` of ``workers`` processes with one thread each (the
   controller and the task coordinates are Python LeafSystems, evaluated every step under
   the GIL, so threads of one process would not run trials in parallel), or the scheduler at
   ``scheduler`` (``Client(address)``); a scheduler that does not answer within
   CONNECT_TIMEOUT is an InputError, never a hang.
2. Every run that has no record is submitted at once, as one task
   (:func:`run_trial`: the run's scenario YAML and its directory, ``<out>/trials/<name>/``).
   The scheduler queues them. A worker that dies mid-trial loses only that attempt: the
   scheduler reruns the task on another worker (up to Dask's
   ``distributed.scheduler.allowed-failures``, 3 by default, after which the run gets a
   record with the ``KilledWorker`` error).
3. A trial that raises is a record with its error (:func:`run_trial` catches it), not a
   failure of the sweep.
4. The client writes each record when the run's future completes, and nothing else writes
   the records, so a killed worker leaves no record of its attempt and none is doubled.
5. Ctrl-C cancels the remaining tasks and closes the cluster; the records written are kept
   and a rerun of the same command submits only the runs without one
   (:class:`SweepInterruptedError`).
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

from drake_hds.errors import InputError
from drake_hds.progress import StatusLine
from drake_hds.sweep.plan import Run, SweepPlan
from drake_hds.sweep.records import (
    RECORDS_FILE,
    TrialRecords,
    check_sweep_file,
    run_key,
    succeeded,
    write_sweep_file,
)

#: How long a --scheduler address may take to answer [s].
CONNECT_TIMEOUT = 5.0


class SweepInterruptedError(Exception):
    """Ctrl-C stopped the sweep; ``recorded`` of ``total`` runs have a record."""

    def __init__(self, recorded: int, total: int):
        super().__init__(f"{recorded} of {total} runs recorded")
        self.recorded = recorded
        self.total = total


class SweepCancelledError(RuntimeError):
    """The scheduler cancelled a run (it lost the client, or was closed)."""


def one_line(error: BaseException) -> str:
    """``Type: the first line of the message``, as a record's error."""
    text = str(error).strip()
    return f"{type(error).__name__}: {text.splitlines()[0]}" if text else type(error).__name__


class _ThreadStderr(io.TextIOBase):
    """``sys.stderr`` of a worker process: what a trial's thread writes goes to that trial's
    buffer (:func:`_captured_stderr`), anything else to the process's own stderr. Per thread,
    so trials on a worker with several threads keep their output apart."""

    def __init__(self, stream):
        self._stream = stream
        self._local = threading.local()

    def write(self, text: str) -> int:
        return (getattr(self._local, "buffer", None) or self._stream).write(text)

    def flush(self) -> None:
        (getattr(self._local, "buffer", None) or self._stream).flush()

    def fileno(self) -> int:
        return self._stream.fileno()

    def isatty(self) -> bool:
        return self._stream.isatty()

    @property
    def encoding(self) -> str:
        return self._stream.encoding

    @contextlib.contextmanager
    def capture(self) -> Iterator[io.StringIO]:
        self._local.buffer = buffer = io.StringIO()
        try:
            yield buffer
        finally:
            self._local.buffer = None


_install_lock = threading.Lock()


def _captured_stderr() -> contextlib.AbstractContextManager[io.StringIO]:
    with _install_lock:
        if not isinstance(sys.stderr, _ThreadStderr):
            sys.stderr = _ThreadStderr(sys.stderr)
    return sys.stderr.capture()


def run_trial(scenario_yaml: str, out_dir: str, figures: bool = False) -> dict:
    """Runs one trial in a worker: ``run_scenario`` into ``out_dir`` (its summary and signals;
    its figures and diagram graph too with ``figures``, which cost about 3 s a run).

    What the run writes on stderr (e.g. the Graphviz hint) goes to ``out_dir/stderr.txt``
    instead of the worker's stderr, which is the sweep's terminal for a LocalCluster.

    Returns:
        ``{"summary": ..., "trial_time": s}``; with ``"error"`` (one line) if the run raised,
        and then the summary it wrote, if any (a diverged run's), else None.
    """
    from drake_hds._io import write_atomically
    from drake_hds._yaml import load_typed
    from drake_hds.scenario import Scenario, run_scenario

    start = time.perf_counter()
    out = Path(out_dir)
    # A summary.json there is an earlier attempt's, one whose record was never written (the
    # client stopped first); only this attempt's may be read below.
    (out / "summary.json").unlink(missing_ok=True)
    result: dict = {"summary": None}
    with _captured_stderr() as captured:
        try:
            scenario = load_typed(Scenario, data=scenario_yaml, where="trial scenario")
            result["summary"] = run_scenario(scenario, out_dir=out, progress=False,
                                             figures=figures)
        except Exception as e:
            result["error"] = one_line(e)
            with contextlib.suppress(OSError, ValueError):
                result["summary"] = json.loads((out / "summary.json").read_text())
    text = captured.getvalue()
    if text:
        out.mkdir(parents=True, exist_ok=True)
        write_atomically(out / "stderr.txt", lambda tmp: tmp.write_text(text))
    result["trial_time"] = time.perf_counter() - start
    return result


@contextlib.contextmanager
def dask_client(*, workers: int | None, scheduler: str | None):
    """A Dask client of a new LocalCluster, or of the scheduler at ``scheduler`` (fact 1).

    Raises:
        InputError: the scheduler address is malformed or nothing answers there in time.
    """
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except OSError as e:
            raise InputError(f"--scheduler {scheduler}: no scheduler answered within "
                             f"{CONNECT_TIMEOUT:g} s ({e})") from None
        except (ValueError, TypeError) as e:
            raise InputError(f"--scheduler {scheduler}: expected an address such as "
                             f"tcp://HOST:8786 ({e})") from None
        with client:
            yield client
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


def _format_duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    if seconds >= 60:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds}s"


class SweepProgress:
    """The progress line on stderr (:class:`drake_hds.progress.StatusLine`): runs done of
    all, failures (no success, errors included), errors, and the time left at this session's
    rate. On a terminal one line, rewritten; otherwise a line per finished run."""

    def __init__(self, total: int, recorded: list[dict], *, enabled: bool,
                 label: str = "sweep"):
        """``recorded``: the records of earlier sessions, counted as done; ``label``: the
        command the line names."""
        self._line = StatusLine()
        self._label = label
        self._enabled = enabled
        self._total = total
        self._done = self._start_done = len(recorded)
        self._failed = sum(not succeeded(r) for r in recorded)
        self._errors = sum("error" in r for r in recorded)
        self._start = time.perf_counter()

    def update(self, record: dict) -> None:
        self._done += 1
        self._failed += not succeeded(record)
        self._errors += "error" in record
        if not self._enabled:
            return
        rate = (self._done - self._start_done) / (time.perf_counter() - self._start)
        left = self._total - self._done
        eta = _format_duration(left / rate) if left and rate > 0 else "-"
        self._line.show(f"{self._label}: {self._done}/{self._total} runs, {self._failed} failed "
                        f"({self._errors} errors), ETA {eta}", width=70)

    def close(self) -> None:
        if self._enabled:
            self._line.close()


def _task_error(error: BaseException) -> str:
    """The record's error of a task that failed outside :func:`run_trial`'s own handling:
    Dask's KilledWorker message names the task's key, which differs from run to run."""
    from distributed import KilledWorker

    if isinstance(error, KilledWorker):
        return "KilledWorker: every worker that ran this trial died (see the worker logs)"
    return one_line(error)


def _record(run: Run, outcome: dict) -> dict:
    """The record of ``run`` (records.py, fact 2): ``compare`` when the run has a --compare
    value or another value that tells it apart (:attr:`Run.compare_value`)."""
    record = {"index": run.index}
    if run.compare is not None or run.compare_value is not None:
        record["compare"] = run.compare_value
    record["parameters"] = run.parameters
    record["summary"] = outcome.get("summary")
    if "error" in outcome:
        record["error"] = outcome["error"]
    record["trial_time"] = outcome.get("trial_time")
    return record


def run_sweep(
    plan: SweepPlan,
    runs: list[Run],
    out_dir: Path,
    *,
    workers: int | None,
    scheduler: str | None,
    progress: bool,
    figures: bool = False,
) -> list[dict]:
    """Runs every run of ``runs`` that has no record in ``out_dir``, appending their records
    (each run's figures too, with ``figures``).

    Checks the directory first (reading only), then connects, and writes ``sweep.json``
    only once the cluster is there: bad input leaves nothing behind. With every run
    recorded, no cluster is started.

    Returns:
        The records of ``runs``, in their order.

    Raises:
        InputError: the directory holds another sweep; the scheduler cannot be reached.
        SweepInterruptedError: Ctrl-C (the records written so far are kept).
        SweepCancelledError: the scheduler cancelled a run.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: expected a directory, found a file")
    parameters = plan.parameters()
    new = check_sweep_file(out_dir, parameters)
    records = TrialRecords(out_dir / RECORDS_FILE)
    keys = [run_key(run.index, run.compare_value) for run in runs]
    todo = [run for run, key in zip(runs, keys, strict=True) if key not in records]
    if progress:
        where = scheduler or f"{workers} local worker{'s' if workers != 1 else ''}"
        print(f"sweep: {len(runs)} runs, {len(runs) - len(todo)} recorded, running "
              f"{len(todo)} on {where}", file=sys.stderr)
    if todo:
        try:
            with dask_client(workers=workers, scheduler=scheduler) as client:
                if new:
                    write_sweep_file(out_dir, parameters)
                bar = SweepProgress(len(runs), list(records.records.values()),
                                    enabled=progress)
                try:
                    run_on_client(client, todo, records, out_dir, bar=bar,
                                  scheduler=scheduler, progress=progress, figures=figures)
                finally:
                    bar.close()
        except KeyboardInterrupt:
            raise SweepInterruptedError(len(records), len(runs)) from None
    elif new:
        write_sweep_file(out_dir, parameters)
    return [records.records[key] for key in keys]


def run_on_client(
    client,
    todo: list[Run],
    records: TrialRecords,
    out_dir: Path,
    *,
    bar: SweepProgress,
    scheduler: str | None,
    progress: bool,
    figures: bool = False,
    on_record: Callable[[Run, dict], None] | None = None,
    label: str = "sweep",
) -> None:
    """Submits ``todo`` to ``client`` and appends each record to ``records`` as its future
    completes (facts 2-5), counting it into ``bar`` and then passing the run and its record
    to ``on_record``. The runs' directories are ``out_dir/trials/<run.name>``.

    Raises:
        KeyboardInterrupt: Ctrl-C, after cancelling the runs not yet recorded.
        SweepCancelledError: the scheduler cancelled a run.
    """
    from dask.distributed import as_completed

    if progress and scheduler and not client.scheduler_info()["workers"]:
        print(f"{label}: waiting for workers to join {scheduler}", file=sys.stderr)
    trials_dir = out_dir.resolve() / "trials"
    futures = {
        client.submit(run_trial, run.scenario_yaml, str(trials_dir / run.name), figures,
                      key=f"trial-{run.name}-{uuid.uuid4().hex[:12]}", pure=False): run
        for run in todo
    }
    try:
        with records.open() as appender:
            for future in as_completed(futures):
                run = futures.pop(future)
                if future.status == "finished":
                    outcome = future.result()
                elif future.status == "error":
                    outcome = {"error": _task_error(future.exception())}
                else:
                    raise SweepCancelledError(
                        f"the scheduler cancelled trial {run.name} ({future.status}); rerun "
                        f"the command to complete the {label}"
                    )
                record = _record(run, outcome)
                if appender.append(record):
                    bar.update(record)
                    if on_record is not None:
                        on_record(run, record)
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
