"""The ``drake-hds`` command.

Each sub-command has an ``_add_<name>_parser`` function that declares its arguments and sets
``func`` to the function that runs it. A run function returns the exit code. Bad input raises
:class:`drake_hds.errors.InputError`, printed as one line with exit code 2; a diverged
simulation exits 3 and Ctrl-C 130 (:data:`EXIT_CODES`, under every ``--help``).
"""

from __future__ import annotations

import argparse
import logging
import sys

from drake_hds.errors import InputError, SimulationDivergedError


def _add_analyse_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "analyse", help="Fixed points, stability and bifurcations of the activation dynamics."
    )
    targets = parser.add_subparsers(dest="target", required=True, metavar="TARGET")
    neuron = targets.add_parser(
        "neuron", help="One neuron (paper Eq. 3-4): fixed points, bifurcation stimuli, Fig. 2."
    )
    from drake_hds.neural.cli import add_neuron_arguments, run_analyse_neuron

    add_neuron_arguments(neuron)
    neuron.set_defaults(func=run_analyse_neuron)
    skill = targets.add_parser(
        "skill",
        help="A skill spec's activation dynamics alone: the predicted stages and on/off order "
        "of a sequence skill with the margin of every transition; the winners of a "
        "competitive one over a grid of responsibilities.",
        description="For each sequence skill: the stages its activation dynamics walk through "
        "from rest (each child on reaches its goal, g = 0, then the next fixed point), each "
        "fixed point classified with Linearize, each neuron's margin to the fold that would "
        "flip it, the predicted order of on/off events and the smallest margin; a deadlock, a "
        "cycle or a tie is reported with the stage where it goes wrong (exit code 1). For a "
        "competitive skill: which child wins from rest over a grid of responsibilities, and "
        "the margin. With --skill, --json writes that skill's results; without it, "
        "{spec, skills: [...], smallest_margin, deadlock}.",
    )
    from drake_hds.neural.cli import add_skill_arguments, run_analyse_skill

    add_skill_arguments(skill)
    skill.set_defaults(func=run_analyse_skill)


def _add_compile_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "compile",
        help="Write a skill's W_i and W_g from precedence relations, and certify them by "
        "analysing the result.",
        description="Reads relations such as 'B starts when A reaches its goal', 'A stops "
        "when B starts', 'A waits while B runs' and 'A and B run together', writes W_i and W_g "
        "with the weights of the paper's Section IV (-4 inhibition, -1.5 for one goal, -0.8 "
        "each for several), walks the stages of the result (as 'analyse skill') and refuses, "
        "naming the relation, when one is not realised or a margin is below --margin (exit "
        "code 1, nothing written).",
    )
    from drake_hds.skills.compile import add_compile_arguments, run_compile

    add_compile_arguments(parser)
    parser.set_defaults(func=run_compile)


def _add_view_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "view", help="Show a robot scene in Meshcat; --html FILE writes a static HTML of it.",
        description="Builds a scene (a name of drake_hds.robot's scenes or a *.dmd.yaml file) "
        "in its default pose and shows it in Meshcat (the URL is printed), or with --html "
        "writes a static HTML page of it that a browser opens without a server.",
    )
    from drake_hds.robot.view import add_view_arguments, run_view

    add_view_arguments(parser)
    parser.set_defaults(func=run_view)


def _add_simulate_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="Run a scenario: the skill hierarchy takes its object under physics.",
        description="Simulates a scenario and writes summary.json, signals.npz, Fig. 5 style "
        "figures (with a disturbance the Fig. 6 style activations.png, with a re-entered "
        "sequence <skill>.reentry.png), replay.html and diagram.dot (and diagram.svg with "
        "Graphviz) into --out. "
        "summary.json holds success, the skill that ran, the on/off events (on above 0.6, off "
        "below 0.4), lift_time (when the target object was lifted, for good), left_table "
        "(when it fell off the table, or null), "
        "dropped (lifted above 10 cm and back below 1 cm), disturbance_time (the first "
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
    parser.add_argument("--out", metavar="DIR", help="output directory (default out/<name>)")
    parser.add_argument("--meshcat", action="store_true",
                        help="show the run live in Meshcat (printed URL)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=_run_simulate)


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


def _run_simulate(args) -> int:
    from pathlib import Path

    from drake_hds.scenario import load_scenario, resolve_skill_spec, run_scenario
    from drake_hds.skills import load_skill_spec

    scenario = load_scenario(args.scenario, args.overrides)
    # Check the skill spec too before anything is started or written.
    load_skill_spec(resolve_skill_spec(scenario))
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
                           progress=not args.no_progress)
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


def _add_sweep_parser(subparsers) -> None:
    from drake_hds.sweep.cli import DESCRIPTION, add_sweep_arguments, run_sweep_command

    parser = subparsers.add_parser(
        "sweep",
        help="Monte Carlo trials of a scenario on Dask distributed (--vary KEY=uniform(a,b) "
        "...): success rate with its interval, binned along each varied key; --compare.",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_sweep_arguments(parser)
    parser.set_defaults(func=run_sweep_command)


def _add_render_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "render", help="Draw the diagram graph of a skill hierarchy (diagram.dot, .svg): "
        "the scene, the predictor and the sub-Diagram 'skill_hierarchy', its MPs and ADs one "
        "level down."
    )
    parser.add_argument("spec", metavar="SPEC", help="a skill spec (e.g. diagrams/grasp_box.yaml)")
    parser.add_argument("--scene", default=None,
                        help="the scene to build it on (default: the undisturbed scenario's)")
    parser.add_argument("--max-depth", type=int, default=None, metavar="N",
                        help="expand nested diagrams N levels deep (default all)")
    parser.add_argument("--out", default="diagram.dot", metavar="FILE.dot",
                        help="where to write the graph (default diagram.dot)")
    parser.set_defaults(func=_run_render)


def _run_render(args) -> int:
    from drake_hds._io import check_writable
    from drake_hds.outputs.diagram_graph import GRAPHVIZ_HINT, write_diagram_graph
    from drake_hds.prediction import PredictorConfig
    from drake_hds.scenario import Scenario, build_scenario_diagram, default_scene

    out = check_writable(args.out, key="--out", suffixes=(".dot",))
    if args.max_depth is not None and args.max_depth < 0:
        raise InputError(f"--max-depth: expected an integer >= 0, got {args.max_depth}")
    from drake_hds.paths import find_skill_spec

    spec = find_skill_spec(args.spec, key=f"SPEC {args.spec}")
    scenario = Scenario(name="render", skill_spec=str(spec), scene=args.scene or default_scene(),
                        predictor=PredictorConfig(enabled=True))
    built = build_scenario_diagram(scenario, meshcat=None, log_signals=False)
    svg = write_diagram_graph(built.diagram, out, max_depth=args.max_depth)
    print(f"wrote {out.resolve()}" + (f" and {svg.resolve()}" if svg else ""))
    if svg is None:
        print(GRAPHVIZ_HINT, file=sys.stderr)
    return 0


def _add_bench_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="Real-time factors of the full hierarchy against the physics floor (its plant "
        "replaying the hierarchy's actuation) and the plant alone.",
        description="Runs the scenario's hierarchy once to record the actuation at every "
        "plant step and the "
        "first contact of the hand with the target object, then times the hierarchy (no recording)"
        " and the physics floor (the same plant driven by the recorded actuation, C++ systems "
        "only) back to back, each split at the contact start. --json writes plant_alone, hierarchy"
        " and physics_floor ({wall_time, real_time_factor, ms_per_step, before_contact, "
        "in_contact}), overhead_ratio (hierarchy / floor wall), cost_ratio (hierarchy / plant "
        "alone), contact_time, with the predictor on predictor {num_predictions, wall_time, "
        "ms_per_horizon, share} and overhead_ratio_without_predictor, and callbacks_per_step (per "
        "kind of system: calls and exclusive us per plant step in the recording run). The run "
        "starts as simulate starts it.",
    )
    parser.add_argument("--scenario", default="undisturbed", metavar="NAME|FILE",
                        help="a scenario in diagrams/scenarios/ or a file (default undisturbed)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides", help="override a scenario field, as in simulate "
                        "(repeatable)")
    parser.add_argument("--no-progress", action="store_true",
                        help="do not name the runs or show the recording's progress on stderr")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated seconds (default the scenario's)")
    parser.add_argument("--profile", type=int, default=0, metavar="N",
                        help="also print the N functions with the most own time")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    parser.set_defaults(func=_run_bench)


def _run_bench(args) -> int:
    from drake_hds._io import check_writable, write_json
    from drake_hds.bench import run_bench
    from drake_hds.scenario import load_scenario

    if args.json:
        check_writable(args.json, key="--json")
    if args.duration is not None and not args.duration > 0:
        raise InputError(f"--duration: expected a time > 0 s, got {args.duration}")
    if args.profile < 0:
        raise InputError(f"--profile: expected a number of functions >= 0, got {args.profile}")
    figures = run_bench(load_scenario(args.scenario, args.overrides), duration=args.duration,
                        profile=args.profile, progress=not args.no_progress)
    from drake_hds.bench import format_figures

    print(format_figures(figures))
    if "profile" in figures:
        print(figures["profile"])
    if args.json:
        write_json(args.json, figures)
        print(f"wrote {args.json}")
    return 0


class _Parser(argparse.ArgumentParser):
    """Reports a usage error as one line (and exit code 2), like every other bad input."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


#: The exit codes of every command but ``sweep`` (which documents its own).
EXIT_CODES = (
    "exit codes: 0 done (simulate: and the task achieved); 1 done, not achieved (simulate: no "
    "success; analyse skill: a deadlock, cycle or tie; compile: a relation not realised); 2 "
    "bad input, or a file that cannot be read or written; 3 the simulation diverged; 130 "
    "interrupted (Ctrl-C)."
)


def _add_exit_codes(parser: argparse.ArgumentParser) -> None:
    """Puts EXIT_CODES under the help of ``parser`` and of every sub-command below it."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                if name != "sweep":
                    sub.epilog = EXIT_CODES
                _add_exit_codes(sub)


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="drake-hds",
        description="Robot skills from movement primitives and hierarchical dynamical systems.",
        epilog=EXIT_CODES,
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_analyse_parser(subparsers)
    _add_compile_parser(subparsers)
    _add_view_parser(subparsers)
    _add_simulate_parser(subparsers)
    _add_sweep_parser(subparsers)
    _add_render_parser(subparsers)
    _add_bench_parser(subparsers)
    _add_exit_codes(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"drake-hds: error: {e}", file=sys.stderr)
        return 2
    except SimulationDivergedError as e:
        print(f"drake-hds: diverged: {e}", file=sys.stderr)
        return 3
    except OSError as e:
        where = f"{e.filename}: " if e.filename else ""
        print(f"drake-hds: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("drake-hds: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
