"""``drake-hds bench``: the options of :func:`drake_hds.bench.run_bench` and its printed
figures."""

from drake_hds.errors import InputError


def add_parser(subparsers) -> None:
    """Declares ``drake-hds bench`` in ``subparsers``."""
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
    parser.set_defaults(func=run_bench_command)


def run_bench_command(args) -> int:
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


