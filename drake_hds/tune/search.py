"""Running a tune: CMA-ES generations of candidates on Dask, then the held-out comparison.

1. ``--out`` holds ``tune.json`` (the parameters, :meth:`TunePlan.parameters`), ``study.db``
   (the optuna study, SQLite), ``trials.jsonl`` (one record per run as it finishes, written
   by :class:`drake_hds.sweep.records.TrialRecords`; ``compare`` is ``{"candidate": n}`` or
   ``{"held_out": "start" | n}``) and ``trials/<run>/``. A rerun with other parameters into
   the same ``--out`` is refused; a larger ``--budget`` or ``--held-out`` extends the tune.
   The cluster is connected before anything is written, so bad input leaves nothing behind.
2. The sampler is optuna's CmaEsSampler, seeded with --seed, with the population of
   :func:`drake_hds.tune.plan.population_size`, its mean starting at the middle of the
   ``--param`` box and its step size a sixth of each range (optuna's defaults; optuna 4.9
   deprecated setting them, so to start from the current values centre the ranges on them).
   Its search space is the box from the first trial on (:class:`BoxCmaEsSampler`) and it has
   no start-up trials: optuna otherwise samples trials independently until one has completed,
   and the first generation, asked at once, would be random search.
3. A generation: its candidates are asked of the study (each an optuna trial with its
   ``generation`` as a user attribute), all their runs are submitted at once
   (:func:`drake_hds.sweep.runner.run_on_client`), and each candidate's score
   (:func:`drake_hds.tune.report.score`) is told as soon as its last trial is recorded. The
   next generation is asked once every candidate of this one is told.
4. Resuming: a candidate asked but not told (the study's RUNNING trials) is taken up again
   with its parameters from the study, and its recorded trials are not run again; a trial
   asked without its parameters or generation (an interrupted ask) is marked failed and a
   new candidate takes its place. So Ctrl-C loses no record and the same command goes on.
5. Once the budget's generations are told, the best candidate (the highest score, the
   earliest of equal ones) and the starting parameters run the held-out draws, and the
   report is written (:func:`drake_hds.tune.report.write_report`).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from typing import Any

import optuna
from optuna.distributions import FloatDistribution
from optuna.trial import FrozenTrial, TrialState

from drake_hds._io import write_json
from drake_hds.errors import InputError
from drake_hds.sweep.plan import Run
from drake_hds.sweep.records import (
    RECORDS_FILE,
    TrialRecords,
    check_parameters_file,
    run_key,
)
from drake_hds.sweep.runner import SweepProgress, dask_client, run_on_client
from drake_hds.tune.plan import START, TunePlan
from drake_hds.tune.report import build_report, score, write_report

TUNE_FILE = "tune.json"
STUDY_FILE = "study.db"
STUDY_NAME = "tune"
#: The user attribute of a candidate's generation.
GENERATION = "generation"


class TuneInterruptedError(Exception):
    """Ctrl-C stopped the tune; ``recorded`` runs have a record."""

    def __init__(self, recorded: int):
        super().__init__(f"{recorded} runs recorded")
        self.recorded = recorded


class BoxCmaEsSampler(optuna.samplers.CmaEsSampler):
    """optuna's CMA-ES over a search space known before the first trial (fact 2)."""

    def __init__(self, box: dict[str, FloatDistribution], **kwargs: Any):
        super().__init__(**kwargs)
        self._box = box

    def infer_relative_search_space(self, study, trial) -> dict[str, FloatDistribution]:
        return dict(self._box)


def box(plan: TunePlan) -> dict[str, FloatDistribution]:
    """The search space: each --param's [LOW, HIGH]."""
    return {p.key: FloatDistribution(p.low, p.high) for p in plan.params}


def open_study(plan: TunePlan, out_dir: Path) -> optuna.Study:
    """The study in ``out_dir/study.db``, created or loaded."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = BoxCmaEsSampler(box(plan), popsize=plan.population, seed=plan.seed,
                              n_startup_trials=0)
    storage = optuna.storages.RDBStorage(f"sqlite:///{(out_dir / STUDY_FILE).resolve()}")
    return optuna.create_study(storage=storage, study_name=STUDY_NAME, sampler=sampler,
                               direction="maximize", load_if_exists=True)


def candidates_of(study: optuna.Study) -> list[FrozenTrial]:
    """The told candidates, by number."""
    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            if GENERATION in t.user_attrs]


def best_candidate(study: optuna.Study) -> FrozenTrial:
    """The highest score, the earliest of equal ones (fact 5)."""
    return max(candidates_of(study), key=lambda t: (t.value, -t.number))


class _Session:
    """One session of a tune: its cluster (connected on first need), records and progress."""

    def __init__(self, plan: TunePlan, out_dir: Path, records: TrialRecords, *,
                 workers: int | None, scheduler: str | None, progress: bool,
                 stack: contextlib.ExitStack):
        self.plan, self.out_dir, self.records = plan, out_dir, records
        self.workers, self.scheduler, self.progress = workers, scheduler, progress
        self._stack = stack
        self._client = None
        self.total = plan.tuning_trials + 2 * plan.held_out

    def client(self):
        if self._client is None:
            self._client = self._stack.enter_context(
                dask_client(workers=self.workers, scheduler=self.scheduler))
        return self._client

    def say(self, text: str) -> None:
        if self.progress:
            print(f"tune: {text}", file=sys.stderr)

    def run(self, runs: list[Run], on_record=None) -> None:
        """Runs those of ``runs`` without a record."""
        todo = [r for r in runs if run_key(r.index, r.compare_value) not in self.records]
        if not todo:
            return
        bar = SweepProgress(self.total, list(self.records.records.values()),
                            enabled=self.progress, label="tune")
        try:
            run_on_client(self.client(), todo, self.records, self.out_dir, bar=bar,
                          scheduler=self.scheduler, progress=self.progress,
                          on_record=on_record, label="tune")
        finally:
            bar.close()

    def records_of(self, runs: list[Run]) -> list[dict] | None:
        """The records of ``runs``, or None while one is missing."""
        keys = [run_key(r.index, r.compare_value) for r in runs]
        if any(k not in self.records for k in keys):
            return None
        return [self.records.records[k] for k in keys]


def _pending(study: optuna.Study, keys: set[str]) -> list[FrozenTrial]:
    """The candidates asked and not told (fact 4), after failing the broken ones."""
    pending = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if GENERATION in t.user_attrs and set(t.params) == keys:
            pending.append(t)
        else:
            study.tell(t.number, state=TrialState.FAIL)
    return pending


def _generation(session: _Session, study: optuna.Study, g: int,
                pending: dict[int, dict[str, float]]) -> None:
    """Runs generation ``g``'s candidates ``pending`` (their parameters by number) and tells
    their scores (fact 3)."""
    plan = session.plan
    runs = {number: plan.candidate_runs(number, g, values) for number, values in pending.items()}

    def tell(number: int) -> None:
        records = session.records_of(runs[number])
        if records is not None:
            study.tell(number, score(records, plan.duration))
            del runs[number]

    for number in list(runs):
        tell(number)
    draws = plan.draws(g)
    todo = [r for rs in runs.values() for r in rs]
    session.say(f"generation {g + 1}/{plan.generations}: {len(pending)} candidates on draws "
                f"{draws.start}-{draws.stop - 1}, {len(pending) - len(runs)} already told")

    def on_record(run: Run, record: dict) -> None:
        if run.compare_value["candidate"] in runs:
            tell(run.compare_value["candidate"])

    session.run(todo, on_record=on_record)
    best = best_candidate(study)
    values = ", ".join(f"{k}={v:.4g}" for k, v in best.params.items())
    session.say(f"generation {g + 1}/{plan.generations} done; best so far candidate "
                f"{best.number}, score {best.value:.4f} ({values})")


def search(session: _Session, study: optuna.Study) -> None:
    """Every generation of the budget, resumed where the study stands (facts 3-4)."""
    plan = session.plan
    keys = {p.key for p in plan.params}
    while True:
        pending = _pending(study, keys)
        told: dict[int, int] = {}
        for t in candidates_of(study):
            told[t.user_attrs[GENERATION]] = told.get(t.user_attrs[GENERATION], 0) + 1
        g = 0
        while told.get(g, 0) >= plan.population:
            g += 1
        if g >= plan.generations:
            return
        candidates: dict[int, dict[str, float]] = {}
        for t in pending:
            if t.user_attrs[GENERATION] == g:
                candidates[t.number] = dict(t.params)
            else:
                study.tell(t.number, state=TrialState.FAIL)
        for _ in range(plan.population - told.get(g, 0) - len(candidates)):
            trial = study.ask(fixed_distributions=box(plan))
            trial.set_user_attr(GENERATION, g)
            candidates[trial.number] = dict(trial.params)
        _generation(session, study, g, candidates)


def run_tune(plan: TunePlan, out_dir: Path, *, workers: int | None, scheduler: str | None,
             progress: bool) -> dict:
    """Runs the tune into ``out_dir``, or what a former session left of it, and writes its
    report.

    Returns:
        The report (report.json's content).

    Raises:
        InputError: the directory holds another tune; the scheduler cannot be reached.
        TuneInterruptedError: Ctrl-C (the records and the study are kept).
        drake_hds.sweep.runner.SweepCancelledError: the scheduler cancelled a run.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: expected a directory, found a file")
    parameters = plan.parameters()
    new = check_parameters_file(out_dir, parameters, name=TUNE_FILE, what="tune",
                                extendable=("budget", "held_out"))
    if (out_dir / TUNE_FILE).exists() and not (out_dir / STUDY_FILE).exists():
        raise InputError(f"--out {out_dir}: has {TUNE_FILE} but no {STUDY_FILE}; expected a "
                         f"tune's directory or a new one")
    records = TrialRecords(out_dir / RECORDS_FILE)
    try:
        with contextlib.ExitStack() as stack:
            session = _Session(plan, out_dir, records, workers=workers, scheduler=scheduler,
                               progress=progress, stack=stack)
            where = scheduler or f"{workers} local worker{'s' if workers != 1 else ''}"
            session.say(f"{plan.generations} generations of {plan.population} candidates x "
                        f"{plan.trials_per_candidate} draws, then 2 x {plan.held_out} "
                        f"held-out runs; {len(records)} recorded; on {where}")
            if new:
                session.client()
                out_dir.mkdir(parents=True, exist_ok=True)
            # The study before tune.json: an interrupted start leaves no tune.json without it.
            study = open_study(plan, out_dir)
            if new:
                write_json(out_dir / TUNE_FILE, parameters)
            search(session, study)
            return _held_out(session, study)
    except KeyboardInterrupt:
        raise TuneInterruptedError(len(records)) from None


def _held_out(session: _Session, study: optuna.Study) -> dict:
    """Fact 5: the held-out runs of the start and the best, and the report."""
    plan = session.plan
    best = best_candidate(study)
    start_runs = plan.held_out_runs(START, None)
    best_runs = plan.held_out_runs(best.number, best.params)
    session.say(f"held-out: the start and candidate {best.number} on {plan.held_out} draws")
    session.run(start_runs + best_runs)
    candidates = []
    for t in candidates_of(study):
        g = t.user_attrs[GENERATION]
        runs = plan.candidate_runs(t.number, g, t.params)
        candidates.append({"number": t.number, "generation": g,
                           "params": {p.key: t.params[p.key] for p in plan.params},
                           "score": t.value, "records": session.records_of(runs)})
    best_entry = next(c for c in candidates if c["number"] == best.number)
    report = build_report(plan, candidates, best_entry,
                          {START: session.records_of(start_runs),
                           "best": session.records_of(best_runs)})
    write_report(report, session.out_dir)
    return report
