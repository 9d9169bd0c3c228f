"""A sweep directory's ``sweep.json`` and ``trials.jsonl``.

1. ``sweep.json`` holds the command's parameters (:meth:`SweepPlan.parameters`). The first run
   writes it; a later run into the same directory with other parameters is refused, naming
   the first that differs, so that trials of two sweeps never mix. The one exception is a
   larger ``trials``: a trial's draws depend on (seed, index) alone, so the trials already
   recorded are those of the larger sweep too, and it runs only the new ones (and rewrites
   ``sweep.json``).
2. ``trials.jsonl`` has one JSON record per line, appended by the client process alone (one
   write and flush per record) as each run's future completes. A record: ``index``,
   ``compare`` (the --compare value, only with --compare), ``parameters`` (the drawn values
   and the drawn ``random_seed``), ``summary`` (the run's summary.json, or null), ``error``
   (one line, only if the run failed) and ``trial_time`` (the worker's wall time for the whole
   run, building and writing included [s]).
3. A run is identified by (index, compare value). Reading keeps the first record of each
   run; appending skips a run that already has one. A run with a record is done: a rerun of
   the sweep submits only the others.
4. A last line without its newline is a write that was cut short (the client killed while
   writing): reading ignores it and the next append first cuts it off.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from drake_hds._io import write_json
from drake_hds.errors import InputError

SWEEP_FILE = "sweep.json"
RECORDS_FILE = "trials.jsonl"


def value_key(value) -> str:
    """A --compare value as the records compare it: its JSON text (a value read back from
    the records equals the one parsed from the command)."""
    return json.dumps(value, sort_keys=True)


def run_key(index: int, compare=None) -> tuple[int, str]:
    """A run's identity in the records (fact 3)."""
    return index, value_key(compare)


def record_key(record: dict) -> tuple[int, str]:
    return run_key(record["index"], record.get("compare"))


def succeeded(record: dict) -> bool:
    """The run succeeded: no error and its summary says success."""
    return "error" not in record and bool((record.get("summary") or {}).get("success"))


def check_sweep_file(out_dir: Path, parameters: dict) -> bool:
    """Checks that ``out_dir`` holds no sweep or one with these parameters, or with fewer
    trials (fact 1); True if :func:`write_sweep_file` must (re)write it: it holds none yet, or
    this sweep extends it. Reads only.

    Raises:
        InputError: the directory holds another sweep (or records without a sweep.json).
    """
    return check_parameters_file(out_dir, parameters, name=SWEEP_FILE, what="sweep",
                                 extendable=("trials",))


def check_parameters_file(out_dir: Path, parameters: dict, *, name: str, what: str,
                          extendable: tuple[str, ...]) -> bool:
    """Checks that ``out_dir`` holds no parameters file ``name`` (of a ``what``: "sweep",
    "tune") or one with these parameters, where an integer of ``extendable`` may be larger
    now (fact 1); True if it must be (re)written: there is none yet, or these parameters
    extend it. Reads only.

    Raises:
        InputError: the directory holds another ``what`` (or records without ``name``).
    """
    path = out_dir / name
    if not path.exists():
        if (out_dir / RECORDS_FILE).exists():
            raise InputError(f"--out {out_dir}: has {RECORDS_FILE} but no {name}; "
                             f"expected a {what}'s directory or a new one")
        return True
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"--out {out_dir}: cannot read {name} ({e})") from None
    extends = False
    for key, value in parameters.items():
        if key in extendable and isinstance(stored.get(key), int) and value > stored[key]:
            extends = True
            continue
        if stored.get(key) != value:
            if key == "base_scenario":
                raise InputError(
                    f"--out {out_dir}: the scenario {parameters['scenario']} loads differently "
                    f"now from when this {what} started (see its {name}); use another --out"
                )
            raise InputError(
                f"--out {out_dir}: holds a {what} with other parameters ({key}: "
                f"{stored.get(key)!r} there, {value!r} now); use another --out or the same "
                f"parameters"
            )
    return extends


def write_sweep_file(out_dir: Path, parameters: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / SWEEP_FILE, parameters)


class TrialRecords:
    """The records of ``trials.jsonl`` (facts 2-4), read when constructed; :meth:`open` for
    appending."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.records: dict[tuple[int, str], dict] = {}
        self._complete_size = 0
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        self._complete_size = data.rfind(b"\n") + 1
        lines = data[: self._complete_size].decode().splitlines()
        for number, line in enumerate(lines, start=1):
            try:
                record = json.loads(line)
                key = record_key(record)
            except (ValueError, KeyError, TypeError):
                raise InputError(
                    f"{self.path}:{number}: expected a JSON record with an index"
                ) from None
            self.records.setdefault(key, record)

    def __contains__(self, key: tuple[int, str]) -> bool:
        return key in self.records

    def __len__(self) -> int:
        return len(self.records)

    def open(self) -> _Appender:
        """A context manager whose ``append(record)`` writes a record (fact 2)."""
        return _Appender(self)


class _Appender:
    def __init__(self, records: TrialRecords):
        self._records = records
        self._file = None

    def __enter__(self) -> _Appender:
        path = self._records.path
        self._file = path.open("ab")
        if self._file.tell() > self._records._complete_size:
            self._file.truncate(self._records._complete_size)  # fact 4
        return self

    def append(self, record: dict) -> bool:
        """Writes ``record`` as one line unless its run has one already; True if written."""
        key = record_key(record)
        if key in self._records.records:
            return False
        line = (json.dumps(record) + "\n").encode()
        self._file.write(line)
        self._file.flush()
        os.fsync(self._file.fileno())
        self._records.records[key] = record
        # The file is whole up to here: the next open must not cut this record off (fact 4).
        self._records._complete_size += len(line)
        return True

    def __exit__(self, *exc) -> None:
        self._file.close()
