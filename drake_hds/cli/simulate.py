"""``drake-hds simulate``: one scenario run (:func:`drake_hds.scenario.run_scenario`), its
outcome in three lines, and its exit code (0 success, 1 none)."""

import json
import logging
import sys

from drake_hds.errors import InputError


def add_parser(subparsers) -> None:
    """Declares ``drake-hds simulate`` in ``subparsers``."""
    parser = subparsers.add_parser(
        "simulate",
        help="Run a scenario: the skill hierarchy takes its object under physics.",
        description="Simulates a scenario and writes summary.json, signals.npz, Fig. 5 style "
        "figures (with a disturbance the Fig. 6 style activations.png, with a re-entered "
        "sequence <skill>.reentry.png), replay.html and diagram.dot (and diagram.svg with "
        "Graphviz) into --out. "
        "summary.json holds success, the skill that ran, the on/off events (on above 0.6, off "
        "below 0.4), lift_time (when the target object was lifted and held, for good), left_table "
        "(when it fell off the table, or null), "
        "dropped (lifted above 10 cm and back below 1 cm), outcome (the first that holds: "
        "diverged, left_table, lifted, dropped, out_of_reach (no skill on at the end and the "
        "object beyond the arm's reach), stalled (no on/off event and no active primitive "
        "0.05 nearer its goal in the last 2 s), not_finished), arm_from_ready (the largest arm "
        "joint distance from the ready posture at the end, rad), disturbance_time (the first "
        "disturbance's start, or null; for one with `after`, when it started in the run), "
        "disturbance_windows (each disturbance's [start, end] as it happened), reaction_time "
        "(from then to the first change of an activation by more than 0.25 against the same "
        "run without its disturbances, simulated up to 2 s after it; null if nothing "
        "changed), regrasp_count (grasp episodes after the first: on events of "
        "the Fingers Close primitives, less one), reentry_count (on events of a sequence's "
        "child after a later child had come on), max_torque_jump (the "
        "largest change of an arm joint torque in one control step within 0.1 s of an on or "
        "off event, N m), hand_rms_jerk (the RMS jerk of the grasp centre from the activation "
        "on, m/s^3), the object's final height and position and the real-time factor.",
    )
    parser.add_argument("scenario", metavar="NAME|FILE",
                        help="a scenario in diagrams/scenarios/ (e.g. undisturbed) or a file")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides", help="override a scenario field, e.g. "
                        "--set duration=8, or of the skill spec, --set spec.skills.Top.tau=[0.2] "
                        "(repeatable)")
    parser.add_argument("--fragment", action="append", default=[], metavar="FRAGMENT.yaml",
                        dest="fragments", help="a spec fragment (as compile and learn write "
                        "them) merged over the skill spec, after the scenario's "
                        "spec_fragments (repeatable)")
    parser.add_argument("--out", metavar="DIR", help="output directory (default out/<name>)")
    parser.add_argument("--meshcat", action="store_true",
                        help="show the run live in Meshcat (printed URL)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_simulate)


def _start_meshcat(*, required: bool):
    from pydrake.geometry import Meshcat

    try:
        return Meshcat()
    except RuntimeError as e:
        if required:
            raise InputError(f"--meshcat: cannot start a Meshcat server ({e})") from None
        print("hint: no Meshcat server could start; replay.html is not written",
              file=sys.stderr)
        return None


def run_simulate(args) -> int:
    from pathlib import Path

    from drake_hds.scenario import load_scenario, load_scenario_spec, run_scenario

    overrides = list(args.overrides)
    if args.fragments:
        # After the --set overrides, so that --fragment adds to a list that --set replaced.
        scenario = load_scenario(args.scenario, overrides)
        fragments = [*scenario.spec_fragments, *(str(f) for f in args.fragments)]
        overrides.append(f"spec_fragments={json.dumps(fragments)}")
    scenario = load_scenario(args.scenario, overrides)
    # Check the skill spec too before anything is started or written.
    load_scenario_spec(scenario)
    out_dir = Path(args.out) if args.out else Path("out") / scenario.name
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: expected a directory, found a file")
    if not args.meshcat:
        # Meshcat still records replay.html; its server's address is only news with --meshcat.
        logging.getLogger("drake").setLevel(logging.WARNING)
    meshcat = _start_meshcat(required=args.meshcat)
    if args.meshcat and meshcat is not None:
        print(f"Meshcat: {meshcat.web_url()}")
    summary = run_scenario(scenario, out_dir=out_dir, meshcat=meshcat,
                           progress=not args.no_progress, overrides=args.overrides)
    first_on = sorted((ev["on"][0], name) for name, ev in summary["events"].items() if ev["on"])
    events = ", ".join(f"{name} {t:.2f}" for t, name in first_on)
    lift, left = summary["lift_time"], summary["left_table"]
    where = (f"off the table at {left:.2f} s" if left is not None else
             f"{abs(round(summary['final_object_height'] * 100, 1)):.1f} cm above the table")
    print(
        f"{scenario.name}: {'success' if summary['success'] else 'no success'}; "
        f"skill {summary['skill']}; lift at "
        f"{'-' if lift is None else f'{lift:.2f} s'}; {summary['object']} {where}; "
        f"real-time factor {summary['real_time_factor']:.2f}"
    )
    print(f"first on: {events or 'none'}")
    print(f"wrote {out_dir}/")
    return 0 if summary["success"] else 1


