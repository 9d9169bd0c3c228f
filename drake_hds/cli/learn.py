"""``drake-hds learn sequence``: a sequence skill's W_i, W_g and tau imitated from a
demonstrated timeline (:mod:`drake_hds.learning`), certified by the stage walk and written
as a spec fragment, with a JSON report and a figure."""

import argparse
import math
import sys
from pathlib import Path

from drake_hds._io import check_writable, write_atomically, write_json
from drake_hds.errors import InputError


def add_parser(subparsers) -> None:
    """Declares ``drake-hds learn`` in ``subparsers``."""
    parser = subparsers.add_parser(
        "learn", help="Imitation learning: a sequence skill's weights from a demonstration.")
    targets = parser.add_subparsers(dest="target", required=True, metavar="TARGET")
    sequence = targets.add_parser(
        "sequence",
        help="Fit a sequence skill's W_i, W_g and tau to a demonstrated timeline and certify "
        "the result.",
        description="Reads a demonstration (a YAML or CSV timeline of the children's on, off "
        "and goal times, or a run's signals.npz), derives precedence relations from the "
        "demonstrated order, compiles them (as 'drake-hds compile'), then fits the weights "
        "compile set (each kept in [-8, 0]) and one tau per neuron (0.02 to 1 s) to the "
        "demonstrated event times by gradient (AutoDiffXd through the activation dynamics, "
        "SNOPT or IPOPT), and certifies the result by the stage walk of 'drake-hds analyse "
        "skill': the demonstrated order, no deadlock, every margin at least --margin. "
        "Writes the fragment (--out), the report (--report, default beside --out as "
        "<out>.json) and the figure (<out>.png). A demonstrated order that cannot be "
        "compiled, or a fit that cannot be certified, is refused with its reason (exit 1, "
        "no fragment written). See docs/learning.md.",
    )
    sequence.add_argument("demo", metavar="DEMO",
                          help="a timeline (.yaml, .csv) or a run's signals.npz: a path, or "
                          "a file name in diagrams/demonstrations/ (e.g. open_first.yaml)")
    sequence.add_argument("--spec", required=True, metavar="SPEC",
                          help="the skill spec: a path, or a file name in diagrams/")
    sequence.add_argument("--skill", required=True, metavar="NAME",
                          help="the sequence skill to learn")
    sequence.add_argument("--out", required=True, metavar="FRAGMENT.yaml",
                          help="where to write the learned skill's spec fragment")
    sequence.add_argument("--report", metavar="REPORT.json",
                          help="where to write the report (default <out stem>.json)")
    sequence.add_argument("--margin", type=float, default=0.2, metavar="S",
                          help="the margin floor of the certificate, stimulus units (default "
                          "0.2, compile's)")
    sequence.add_argument("--window", type=float, default=0.3, metavar="S",
                          help="a child that goes off within this time of another's start "
                          "stops when it starts; children on together longer run together "
                          "(default 0.3 s)")
    sequence.add_argument("--regularization", type=float, default=0.1, metavar="L",
                          help="weight of the pull towards compile's values (default 0.1)")
    sequence.add_argument("--iterations", type=int, default=100, metavar="K",
                          help="the solver's iteration limit (default 100)")
    sequence.set_defaults(func=run_learn_sequence)
    primitive = targets.add_parser(
        "primitive",
        help="Fit a DMP to a demonstrated task-space path and write it as a spec fragment.",
        description="Reads a demonstrated path of one primitive part's task coordinate (a CSV "
        "t,<values...> in the coordinate's units, or a run's signals.npz, where the "
        "coordinate is computed from the logged plant state by forward kinematics with the "
        "scene's MultibodyPlant, over the interval in which --during is first on, by default "
        "the primitive itself), fits a discrete DMP to it (fit_dmp) and writes a fragment in "
        "which that part's primitive is the fitted !DmpConfig. See docs/learning.md.",
    )
    primitive.add_argument("demo", metavar="DEMO",
                           help="a CSV path or a run's signals.npz: a path, or a file name in "
                           "diagrams/demonstrations/ (e.g. reach.csv)")
    primitive.add_argument("--coordinate", required=True, metavar="PRIMITIVE.PART",
                           help="the part whose coordinate was demonstrated, e.g. "
                           "Pre-Grasp.position")
    primitive.add_argument("--out", required=True, metavar="FRAGMENT.yaml",
                           help="where to write the spec fragment")
    primitive.add_argument("--spec", default="grasp_box.yaml", metavar="SPEC",
                           help="the skill spec (default grasp_box.yaml)")
    primitive.add_argument("--scene", metavar="SCENE",
                           help="the scene of the run (signals.npz; default the undisturbed "
                           "scenario's)")
    primitive.add_argument("--during", metavar="CHILD",
                           help="signals.npz: the primitive or skill whose first on interval "
                           "is the demonstration (default the primitive)")
    primitive.add_argument("--basis", type=int, default=30, metavar="N",
                           help="basis functions per dimension (default 30)")
    primitive.set_defaults(func=run_learn_primitive)


def _check(key: str, value: float, *, positive: bool = False) -> None:
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        raise InputError(f"{key}: expected a number {'>' if positive else '>='} 0, got {value}")


def run_learn_sequence(args: argparse.Namespace) -> int:
    """Runs ``drake-hds learn sequence``: exit 0 with the fragment written, 1 refused."""
    from drake_hds.learning import (
        LearningRefusedError,
        figure_sequence,
        format_sequence_fragment,
        learn_sequence,
        load_demonstration,
        sequence_report,
    )
    from drake_hds.paths import find_demonstration, find_skill_spec
    from drake_hds.skills import load_skill_spec

    _check("--margin", args.margin)
    _check("--window", args.window, positive=True)
    _check("--regularization", args.regularization)
    if args.iterations < 1:
        raise InputError(f"--iterations: expected at least 1, got {args.iterations}")
    out = check_writable(args.out, key="--out", suffixes=(".yaml", ".yml"))
    report = check_writable(args.report or out.with_suffix(".json"), key="--report",
                            suffixes=(".json",))
    figure = out.with_suffix(".png")
    spec = load_skill_spec(find_skill_spec(args.spec, key=f"--spec {args.spec}"))
    if args.skill not in spec.skills:
        raise InputError(f"--skill {args.skill}: not a skill of {args.spec} (expected one of "
                         f"{sorted(spec.skills)})")
    entry = spec.skills[args.skill]
    if entry.aggregation != "sequence":
        raise InputError(f"--skill {args.skill}: expected a sequence skill (aggregation "
                         f"sequence), got aggregation {entry.aggregation}")
    demo = load_demonstration(find_demonstration(args.demo, key=f"DEMO {args.demo}"),
                              entry.children, skill=args.skill)
    try:
        result = learn_sequence(entry, demo, skill=args.skill, margin=args.margin,
                                window=args.window, regularization=args.regularization,
                                max_iterations=args.iterations)
    except LearningRefusedError as e:
        print(f"refused: {e}", file=sys.stderr)
        return 1
    width = max(len(c) for c in entry.children)
    print(f"{args.skill}: {len(result.relations)} relations read from {args.demo}; "
          f"{result.solver['solver']} ({result.solver['status']}), cost "
          f"{result.cost[0]:.4g} -> {result.cost[1]:.4g}")
    for e in result.events:
        def ms(x):
            return "   -   " if x is None else f"{x:7.3f}"
        error = "" if e.error is None else f"{e.error * 1000:+8.1f} ms"
        print(f"  {e.child:<{width}} {e.event:<3} demonstrated {ms(e.demonstrated)} "
              f"learned {ms(e.learned)} {error}")
    write_json(report, sequence_report(result))
    fig = figure_sequence(result)
    write_atomically(figure, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    if result.analysis is not None and result.analysis.stages:
        stage, child, margin = result.analysis.smallest_margin
        print(f"stage walk: {result.analysis.outcome}; smallest margin {margin:.3f} "
              f"({child}, stage {stage}), floor {args.margin:g}")
    if not result.ok:
        for reason in result.refusals:
            print(f"refused: {reason}", file=sys.stderr)
        print(f"wrote {report} and {figure}; no fragment", file=sys.stderr)
        return 1
    text = format_sequence_fragment(result, source=str(Path(args.demo)))
    write_atomically(out, lambda tmp: tmp.write_text(text))
    print(f"certified: largest event error {result.max_error * 1000:.1f} ms; wrote {out}, "
          f"{report} and {figure}")
    return 0


def run_learn_primitive(args: argparse.Namespace) -> int:
    """Runs ``drake-hds learn primitive``: exit 0 with the fragment written."""
    from drake_hds.learning.primitive import (
        find_part,
        format_primitive_fragment,
        learn_primitive,
        read_csv_path,
        read_signals_path,
    )
    from drake_hds.paths import find_demonstration, find_skill_spec
    from drake_hds.skills import load_skill_spec

    if args.basis < 2:
        raise InputError(f"--basis: expected at least 2 basis functions, got {args.basis}")
    out = check_writable(args.out, key="--out", suffixes=(".yaml", ".yml"))
    spec = load_skill_spec(find_skill_spec(args.spec, key=f"--spec {args.spec}"))
    name, index, part = find_part(spec, args.coordinate)
    demo = find_demonstration(args.demo, key=f"DEMO {args.demo}")
    if demo.suffix.lower() == ".npz":
        from drake_hds.scenario import default_scene

        if args.during is not None and args.during not in {*spec.primitives, *spec.skills}:
            raise InputError(f"--during {args.during}: not a primitive or skill of "
                             f"{args.spec}")
        times, values = read_signals_path(demo, spec, name, part,
                                          scene=args.scene or default_scene(),
                                          during=args.during)
    elif demo.suffix.lower() == ".csv":
        size = len(part.primitive.goal)
        times, values = read_csv_path(demo, size)
    else:
        raise InputError(f"{demo}: expected a .csv path or a signals .npz, got "
                         f"{demo.suffix or 'a file without extension'}")
    dmp = learn_primitive(times, values, part, name=f"{name}.{part.name}",
                          num_basis=args.basis)
    text = format_primitive_fragment(spec, name, index, dmp, source=str(demo))
    # The fragment must load over the spec as simulate will merge it.
    check = out.with_name(f".{out.name}.check.yaml")
    try:
        check.write_text(text)
        load_skill_spec(Path(spec.source), fragments=[check])
    finally:
        check.unlink(missing_ok=True)
    write_atomically(out, lambda tmp: tmp.write_text(text))
    print(f"{name}.{part.name}: a DMP of {len(times)} samples over {times[-1] - times[0]:.3f} s "
          f"from {values[0].round(4).tolist()} to {values[-1].round(4).tolist()}; wrote {out}")
    return 0
