"""``drake-hds tune``: CMA-ES on named parameters for robustness, on Dask distributed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_hds.cli.sweep import add_cluster_arguments, cluster_workers

DESCRIPTION = """\
Tunes the --param keys (scenario fields or spec.* keys of the skill spec, each in [LOW, HIGH])
for robustness: CMA-ES (optuna's CmaEsSampler, the study in --out/study.db) asks a
generation of candidates at a time, 4 + floor(3 ln n) for n parameters, and each candidate
runs N disturbed trials drawn as `drake-hds sweep --vary` draws them, the same N draws for
every candidate of a generation and new ones for the next. Its score is its success rate
minus 1e-3 x the mean lift time of its successes over the trial's duration (a tie-break:
less than one success in N). The budget buys floor(M / (population x N)) generations. Then
the best candidate and the starting parameters (the scenario's and spec's current values) run
the same K held-out draws, from a seed stream no candidate used, and report.md and
report.json compare them with 95% Wilson intervals; best.yaml holds the best spec parameters
as a skill spec fragment, report.md every best parameter as --set lines.

Every trial is recorded in trials.jsonl as it finishes. The same command again goes on where
a session stopped (Ctrl-C, a crash): recorded trials are not run again and the study
continues; a larger --budget or --held-out extends a tune, other parameters into the same
--out are refused.

Exit codes: 0 the tune done and the report written (whatever the rates); 1 the scheduler
cancelled a run; 2 bad input, or a file that cannot be written; 130 interrupted (Ctrl-C; the
recorded trials and the study are kept).
"""


def add_parser(subparsers) -> None:
    """Declares ``drake-hds tune`` in ``subparsers``."""
    parser = subparsers.add_parser(
        "tune",
        help="CMA-ES on --param KEY=LOW:HIGH for the success rate under --vary disturbances, "
        "on Dask distributed; the best against the start on held-out draws.",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("scenario", metavar="NAME|FILE",
                        help="a scenario in diagrams/scenarios/ (e.g. undisturbed) or a file")
    parser.add_argument("--param", action="append", default=[], required=True,
                        metavar="KEY=LOW:HIGH", dest="params",
                        help="a real-valued key to tune in [LOW, HIGH], e.g. "
                        "--param spec.skills.Frontal.w_p=1:8 (at least two)")
    parser.add_argument("--vary", action="append", default=[], metavar="KEY=DIST",
                        help="a disturbance drawn per trial as in sweep: uniform(a,b), "
                        "normal(m,s) or choice(v1,...) (repeatable)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides", help="override a scenario field in every trial "
                        "(repeatable)")
    parser.add_argument("--trials-per-candidate", type=int, required=True, metavar="N",
                        help="the disturbed trials that score a candidate")
    parser.add_argument("--budget", type=int, required=True, metavar="M",
                        help="the most tuning trials (whole generations; the held-out runs "
                        "come on top)")
    parser.add_argument("--held-out", type=int, required=True, metavar="K",
                        help="the held-out draws on which the best and the start are compared")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="the seed of the draws and of CMA-ES (default 0)")
    add_cluster_arguments(parser, "tune")
    parser.add_argument("--no-stop", action="store_true",
                        help="run every trial to its duration (default: as sweep, a trial "
                        "ends once its outcome is decided)")
    parser.add_argument("--no-progress", action="store_true", help="no progress lines")
    parser.set_defaults(func=run_tune_command)


def run_tune_command(args) -> int:
    """Runs ``drake-hds tune``: 0 once the report is written, 1 if the scheduler cancelled a
    run (Ctrl-C: 130, from :func:`drake_hds.cli.main`)."""
    from drake_hds.tune.plan import START, make_tune_plan

    workers = cluster_workers(args)
    plan = make_tune_plan(args.scenario, params=args.params, vary=args.vary,
                          overrides=args.overrides, seed=args.seed,
                          trials_per_candidate=args.trials_per_candidate, budget=args.budget,
                          held_out=args.held_out, stop=not args.no_stop)
    # Every held-out draw is checked before a cluster starts (a candidate's only when asked).
    plan.held_out_runs(START, None)
    from drake_hds.sweep.report import format_rate
    from drake_hds.sweep.runner import SweepCancelledError
    from drake_hds.tune.search import TuneInterruptedError, run_tune

    out_dir = Path(args.out) if args.out else Path("out") / f"{plan.base.name}-tune"
    try:
        report = run_tune(plan, out_dir, workers=workers, scheduler=args.scheduler,
                          progress=not args.no_progress)
    except TuneInterruptedError as e:
        print(f"drake-hds: interrupted: {e.recorded} trials recorded in {out_dir}/; the same "
              f"command goes on from there", file=sys.stderr)
        return 130
    except SweepCancelledError as e:
        print(f"drake-hds: error: {e}", file=sys.stderr)
        return 1
    held = report["held_out"]
    print(f"{plan.base.name}: held-out start {format_rate(held['start'])}; best (candidate "
          f"{report['best']['number']}) {format_rate(held['best'])}; intervals "
          f"{'apart' if held['apart'] else 'overlap'}")
    print(f"best: {' '.join('--set ' + s for s in report['best']['set'])}")
    print(f"wrote {out_dir}/report.md and {out_dir}/best.yaml")
    return 0
