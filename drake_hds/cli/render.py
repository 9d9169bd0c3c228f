"""``drake-hds render``: the diagram graph of a skill hierarchy on a scene
(:func:`drake_hds.outputs.diagram_graph.write_diagram_graph`)."""

import sys

from drake_hds.errors import InputError


def add_parser(subparsers) -> None:
    """Declares ``drake-hds render`` in ``subparsers``."""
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
    parser.set_defaults(func=run_render)


def run_render(args) -> int:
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


