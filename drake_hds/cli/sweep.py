"""``drake-hds sweep``: Monte Carlo trials of a scenario on Dask distributed, and their report."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from drake_hds.errors import InputError

DESCRIPTION = """\
Runs TRIALS trials of a scenario, each with its own values of the --vary keys, on a local
Dask cluster (--workers) or an existing one (--scheduler), and writes into --out:
sweep.json (the parameters), trials.jsonl (one JSON record per run as it finishes: index,
compare, parameters, summary, error, trial_time), trials/<index>/ (each run's simulate
output; with --compare trials/<index>-<k>/ for the k-th value) and, once every run is
recorded, report.json, report.md and figures: the success rate with its 95% Wilson
interval, overall and binned along each varied key, lift and reaction time distributions,
failures by cause and the completed skills, one column per --compare value.

Keys, in --set, --vary and --compare, are dotted scenario fields (spec.* reaches the skill
spec: spec.skills.Frontal.w_p); an integer part indexes a list: disturbances.0.start is the
start of the first disturbance, objects.<name>.position.0 an object's x. Distributions:
uniform(a,b), normal(m,s), choice(v1,v2,...) (YAML values; commas inside [] or {} do not
split: choice([0,6,0],[0,-6,0])).

Trial k's values come from (--seed, k) alone: --trial k prints its simulate command. Unless
random_seed is given, each trial also gets its own random_seed. The same command run again
into the same --out skips the runs that have a record (after Ctrl-C or a crash it runs the
rest); other parameters into the same --out are refused.

Exit codes: 0 every run recorded and the report written (whatever the success rate; the
report gives it); 1 the scheduler cancelled a run; 2 bad input, or a file that cannot be
written; 130 interrupted (Ctrl-C; the recorded runs are kept).
"""


def add_parser(subparsers) -> None:
    """Declares ``drake-hds sweep`` in ``subparsers``."""
    parser = subparsers.add_parser(
        "sweep",
        help="Monte Carlo trials of a scenario on Dask distributed (--vary KEY=uniform(a,b) "
        "...): success rate with its interval, binned along each varied key; --compare.",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_sweep_arguments(parser)
    parser.set_defaults(func=run_sweep_command)



def add_cluster_arguments(parser: argparse.ArgumentParser, command: str) -> None:
    """Declares ``--workers``, ``--scheduler`` (one or the other) and ``--out`` of a command
    that runs trials on Dask (``command``: ``"sweep"`` or ``"tune"``, its directory's suffix)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="K",
                       help="worker processes of a local cluster (default: the cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on the Dask scheduler at ADDRESS (e.g. tcp://host:8786)")
    parser.add_argument("--out", metavar="DIR",
                        help=f"the {command}'s directory (default out/<name>-{command})")


def cluster_workers(args) -> int | None:
    """The local cluster's worker count of ``args`` (None with ``--scheduler``).

    Raises:
        InputError: ``--workers`` below 1.
    """
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: expected a number of workers >= 1, got {args.workers}")
    return None if args.scheduler else args.workers or len(os.sched_getaffinity(0))


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``drake-hds sweep``."""
    parser.add_argument("scenario", metavar="NAME|FILE",
                        help="a scenario in diagrams/scenarios/ (e.g. undisturbed) or a file")
    parser.add_argument("--trials", type=int, required=True, metavar="N",
                        help="the number of trials (each run once per --compare value)")
    parser.add_argument("--vary", action="append", default=[], metavar="KEY=DIST",
                        help="draw KEY per trial from DIST: uniform(a,b), normal(m,s) or "
                        "choice(v1,v2,...), e.g. --vary disturbances.0.start=uniform(1.0,1.6) "
                        "(repeatable)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides", help="override a scenario field in every trial, e.g. "
                        "--set duration=8 (repeatable)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="the sweep's seed (default 0)")
    add_cluster_arguments(parser, "sweep")
    parser.add_argument("--trial", type=int, metavar="K",
                        help="print the simulate command of trial K and exit")
    parser.add_argument("--compare", metavar="KEY=V1,V2,...",
                        help="run every trial once per value of KEY, e.g. "
                        "--compare predictor.enabled=true,false")
    parser.add_argument("--figures", action="store_true",
                        help="write each trial's figures and diagram graph into trials/<k>/ "
                        "(default: its summary.json and signals.npz only)")
    parser.add_argument("--no-stop", action="store_true",
                        help="run every trial to its duration (default: a scenario without "
                        "stop_when ends each trial once its outcome is decided, "
                        "stop_when={lifted_for: 1.0, off_table: true})")
    parser.add_argument("--no-progress", action="store_true", help="no progress line")


def run_sweep_command(args) -> int:
    """Runs ``drake-hds sweep``: 0 when every run is recorded and the report written, 1 if
    the scheduler cancelled a run. Ctrl-C while the trials are checked or the report written
    (each file is whole or absent) is exit 130 from :func:`drake_hds.cli.main`; during the
    runs, run_sweep says how many are recorded."""
    from drake_hds.sweep.plan import make_plan
    from drake_hds.sweep.report import format_rate, write_report
    from drake_hds.sweep.runner import SweepCancelledError, SweepInterruptedError, run_sweep

    plan = make_plan(args.scenario, trials=args.trials, vary=args.vary,
                     overrides=args.overrides, seed=args.seed, compare=args.compare,
                     stop=not args.no_stop)
    if args.trial is not None:
        if not 0 <= args.trial < plan.trials:
            raise InputError(f"--trial {args.trial}: expected a trial index from 0 to "
                             f"{plan.trials - 1} (--trials {plan.trials})")
        print("\n".join(plan.simulate_commands(args.trial)))
        return 0
    workers = cluster_workers(args)
    runs = plan.runs()
    out_dir = Path(args.out) if args.out else Path("out") / f"{plan.base.name}-sweep"
    try:
        records = run_sweep(plan, runs, out_dir, workers=workers, scheduler=args.scheduler,
                            progress=not args.no_progress, figures=args.figures)
    except SweepInterruptedError as e:
        print(f"drake-hds: interrupted: {e.recorded} of {e.total} runs recorded in "
              f"{out_dir}/; the same command runs the others", file=sys.stderr)
        return 130
    except SweepCancelledError as e:
        print(f"drake-hds: error: {e}", file=sys.stderr)
        return 1
    report = write_report(plan, records, out_dir)
    for column in report["columns"]:
        label = "" if plan.compare is None else f" {column['label']}:"
        print(f"{plan.base.name}:{label} success {format_rate(column['success'])}; "
              f"{column['errors']} errors")
    print(f"wrote {out_dir}/report.md")
    return 0
