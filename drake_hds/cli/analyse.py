"""``drake-hds analyse neuron``: fixed points, bifurcations and Fig. 2 of one neuron;
``drake-hds analyse skill``: the predicted stages and margins of a skill spec's activation
dynamics (:mod:`drake_hds.skills.analysis`)."""

from __future__ import annotations

import argparse
import dataclasses

from drake_hds._io import check_writable, write_atomically, write_json
from drake_hds.errors import InputError
from drake_hds.neural.analysis import (
    NeuronParams,
    bifurcation_stimuli,
    bifurcation_stimuli_by_scan,
    neuron_fixed_points,
    responsibility_threshold,
)

_DEFAULTS = NeuronParams()
_PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def add_parser(subparsers) -> None:
    """Declares ``drake-hds analyse`` in ``subparsers``."""
    parser = subparsers.add_parser(
        "analyse", help="Fixed points, stability and bifurcations of the activation dynamics."
    )
    targets = parser.add_subparsers(dest="target", required=True, metavar="TARGET")
    neuron = targets.add_parser(
        "neuron", help="One neuron (paper Eq. 3-4): fixed points, bifurcation stimuli, Fig. 2."
    )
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
    add_skill_arguments(skill)
    skill.set_defaults(func=run_analyse_skill)



def add_neuron_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``drake-hds analyse neuron``."""
    for name, help_text in (
        ("h", "resting level h < 0"),
        ("w0", "self-excitation weight"),
        ("beta", "steepness of the logistic output"),
        ("kappa", "weight of the cubic term"),
        ("tau", "time constant [s]"),
    ):
        default = getattr(_DEFAULTS, name)
        parser.add_argument(
            f"--{name}", type=float, default=default, help=f"{help_text} (default {default:g})"
        )
    parser.add_argument(
        "--stimuli", type=float, nargs="+", default=[-2.0, -1.0, 0.0, 1.0, 2.0], metavar="S",
        help="stimuli at which to list the fixed points (default -2 -1 0 1 2)",
    )
    parser.add_argument("--a-ad", type=float, default=1.0, dest="a_AD",
                        help="base activation for the responsibility threshold (default 1)")
    parser.add_argument("--w-e", type=float, default=2.0, dest="w_e",
                        help="base-excitation weight for the threshold (default 2)")
    parser.add_argument("--w-r", type=float, default=2.0, dest="w_r",
                        help="responsibility weight for the threshold (default 2)")
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    parser.add_argument("--plot", metavar="FILE",
                        help="write the phase plot and bifurcation diagram (.png, .pdf, .svg)")


def analyse_neuron(neuron: NeuronParams, *, stimuli, a_AD: float, w_e: float, w_r: float) -> dict:
    """The results of ``drake-hds analyse neuron`` as a JSON-ready dict."""
    bifurcations = bifurcation_stimuli(neuron)
    scan = bifurcation_stimuli_by_scan(neuron)
    threshold = None
    if bifurcations and w_r > 0:
        t = responsibility_threshold(neuron, a_AD=a_AD, w_e=w_e, w_r=w_r)
        threshold = {
            "a_AD": t.a_AD, "w_e": t.w_e, "w_r": t.w_r, "r": t.r,
            "stays_on_at_r_zero": t.stays_on_at_zero,
        }
    return {
        "params": dataclasses.asdict(neuron),
        "bifurcation_stimuli": bifurcations,
        "bifurcation_stimuli_scan": scan,
        "fixed_points": [
            {
                "stimulus": s,
                "points": [dataclasses.asdict(p) for p in neuron_fixed_points(neuron, s)],
            }
            for s in stimuli
        ],
        "responsibility_threshold": threshold,
    }


def format_table(results: dict) -> str:
    """The human-readable report of :func:`analyse_neuron`."""
    p = results["params"]
    lines = [
        "Neuron (paper Eq. 3-4): "
        + "  ".join(f"{k} = {v:g}" for k, v in p.items()),
    ]
    bif, scan = results["bifurcation_stimuli"], results["bifurcation_stimuli_scan"]
    if bif:
        diff = max(abs(a - b) for a, b in zip(bif, scan, strict=True)) if scan else float("nan")
        lines += [
            f"Bifurcation stimuli (MathematicalProgram): s_lower = {bif[0]:.6f}, "
            f"s_upper = {bif[1]:.6f}   (dense scan differs by {diff:.1e})",
            f"  the active fixed point vanishes for s < {bif[0]:.4f}; "
            f"the resting one for s > {bif[1]:.4f}",
        ]
    else:
        lines.append("No bifurcation: the neuron is monostable for these parameters.")
    lines += ["", f"{'stimulus':>9} {'u*':>11} {'stable':>7} {'eigenvalue [1/s]':>17}"]
    for entry in results["fixed_points"]:
        for k, point in enumerate(entry["points"]):
            s = f"{entry['stimulus']:9.3f}" if k == 0 else " " * 9
            lines.append(
                f"{s} {point['u']:11.6f} {'yes' if point['stable'] else 'no':>7} "
                f"{point['eigenvalue']:17.4f}"
            )
    t = results["responsibility_threshold"]
    if t is not None:
        lines += [
            "",
            f"Responsibility threshold (a_AD = {t['a_AD']:g}, w_e = {t['w_e']:g}, "
            f"w_r = {t['w_r']:g}): a resting neuron switches on for r > {t['r']:.4f}; "
            f"it {'stays' if t['stays_on_at_r_zero'] else 'does not stay'} on when r drops to 0.",
        ]
    return "\n".join(lines)


def run_analyse_neuron(args: argparse.Namespace) -> int:
    """Runs ``drake-hds analyse neuron``."""
    try:
        neuron = NeuronParams(h=args.h, w0=args.w0, beta=args.beta, kappa=args.kappa,
                              tau=args.tau)
    except ValueError as e:
        # "NeuronParams.tau: ..." -> "--tau: ..."
        raise InputError(str(e).replace("NeuronParams.", "--", 1)) from None
    if args.json:
        check_writable(args.json, key="--json")
    if args.plot:
        check_writable(args.plot, key="--plot", suffixes=_PLOT_SUFFIXES)

    results = analyse_neuron(neuron, stimuli=args.stimuli, a_AD=args.a_AD, w_e=args.w_e,
                             w_r=args.w_r)
    print(format_table(results))
    if args.plot:
        from drake_hds.neural.figures import figure_phase_and_bifurcation

        fig = figure_phase_and_bifurcation(neuron, args.stimuli)
        write_atomically(args.plot, lambda tmp: fig.savefig(tmp, dpi=120))
        print(f"\nwrote {args.plot}")
    if args.json:
        write_json(args.json, results)
        print(f"wrote {args.json}")
    return 0


# ------------------------------------------------------------------ drake-hds analyse skill


def add_skill_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``drake-hds analyse skill``."""
    from drake_hds.skills.analysis import GOAL_MEMORIES

    parser.add_argument("spec", metavar="SPEC", help="a skill spec, e.g. diagrams/grasp_box.yaml")
    parser.add_argument("--skill", metavar="NAME",
                        help="the skill to analyse (default every skill, from the root down)")
    parser.add_argument("--goals", choices=GOAL_MEMORIES, default=GOAL_MEMORIES[0],
                        help="which goals count as reached at a stage: those of the children "
                        "on at the previous stage (active, default) or every goal reached so far "
                        "(latched)")
    parser.add_argument("--grid", type=int, default=5, metavar="N",
                        help="responsibility levels per child of a competitive skill, evenly "
                        "spaced in [0, 1] (default 5)")
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    parser.add_argument("--plot", metavar="FILE",
                        help="write the stages (and competition grids) as a figure "
                        "(.png, .pdf, .svg)")


def run_analyse_skill(args: argparse.Namespace) -> int:
    """Runs ``drake-hds analyse skill``: exit 0 when every sequence analysed is complete and
    has no diagnostic, 1 otherwise (a deadlock, a cycle, a tie or a diagnostic)."""
    from drake_hds.paths import find_skill_spec
    from drake_hds.skills import load_skill_spec
    from drake_hds.skills.analysis import SequenceAnalysis, analyse_competition, walk_sequence
    from drake_hds.skills.report import (
        figure_skill_analyses,
        format_competition,
        format_sequence,
    )

    spec = load_skill_spec(find_skill_spec(args.spec, key=f"SPEC {args.spec}"))
    if args.skill is not None and args.skill not in spec.skills:
        raise InputError(f"--skill {args.skill}: not a skill of {args.spec} (expected one of "
                         f"{sorted(spec.skills)})")
    if args.grid < 2:
        raise InputError(f"--grid: expected at least 2 levels, got {args.grid}")
    if args.json:
        check_writable(args.json, key="--json")
    if args.plot:
        check_writable(args.plot, key="--plot", suffixes=_PLOT_SUFFIXES)

    names = [args.skill] if args.skill else spec.skill_order()
    levels = [k / (args.grid - 1) for k in range(args.grid)]
    analyses = []
    for k, name in enumerate(names):
        params = spec.skills[name]
        if params.aggregation == "sequence":
            analysis = walk_sequence(params, name=name, goal_memory=args.goals)
            text = format_sequence(analysis)
        else:
            analysis = analyse_competition(params, name=name, levels=levels)
            text = format_competition(analysis)
        analyses.append(analysis)
        print(("\n" if k else "") + text)
    failed = [a.skill for a in analyses
              if isinstance(a, SequenceAnalysis) and (not a.ok or a.problems)]
    if len(analyses) > 1:
        print("\nsmallest margin per sequence skill: " + ", ".join(
            f"{a.skill} {a.smallest_margin[2]:.3f}" for a in analyses
            if isinstance(a, SequenceAnalysis)))
    if args.plot:
        fig = figure_skill_analyses(analyses)
        write_atomically(args.plot, lambda tmp: fig.savefig(tmp, dpi=120))
        print(f"\nwrote {args.plot}")
    if args.json:
        if len(analyses) == 1:
            data = analyses[0].to_dict()
        else:
            sequences = [a for a in analyses if isinstance(a, SequenceAnalysis)]
            data = {
                "spec": str(args.spec),
                "skills": [a.to_dict() for a in analyses],
                "smallest_margin": min((a.smallest_margin[2] for a in sequences),
                                       default=None),
                "deadlock": any(a.deadlock for a in sequences),
            }
        write_json(args.json, data)
        print(f"wrote {args.json}")
    if failed:
        print(f"\nnot a clean sequence: {', '.join(failed)}")
    return 1 if failed else 0
