"""The ``drake-hds`` command.

Each sub-command has an ``_add_<name>_parser`` function that declares its arguments and sets
``func`` to the function that runs it. A run function returns the exit code. Bad input raises
:class:`drake_hds.errors.InputError`, which is printed as one line with exit code 2.
"""

from __future__ import annotations

import argparse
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


def _add_view_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "view", help="Show a robot scene in Meshcat; --html FILE writes a static HTML of it."
    )
    from drake_hds.robot.view import add_view_arguments, run_view

    add_view_arguments(parser)
    parser.set_defaults(func=run_view)


class _Parser(argparse.ArgumentParser):
    """Reports a usage error as one line (and exit code 2), like every other bad input."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="drake-hds",
        description="Robot skills from movement primitives and hierarchical dynamical systems.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_analyse_parser(subparsers)
    _add_view_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (InputError, SimulationDivergedError) as e:
        print(f"drake-hds: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
