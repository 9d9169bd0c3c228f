"""The ``drake-hds`` command: the top floor, the argparse of every sub-command.

Each sub-command is a module of this package (``analyse``, ``compile``, ``learn``, ``view``,
``simulate``, ``sweep``, ``tune``, ``render``, ``bench``) with an ``add_parser(subparsers)``
function that declares its arguments and sets ``func`` to the function that runs it; the
library's packages below hold no argparse. A run function returns the exit code. Bad input raises
:class:`drake_hds.errors.InputError`, printed as one line with exit code 2; a diverged
simulation exits 3 and Ctrl-C 130 (:data:`EXIT_CODES`, under every ``--help``).
"""

from __future__ import annotations

import argparse
import sys

from drake_hds.cli import analyse, bench, learn, render, simulate, sweep, tune, view
from drake_hds.cli import compile as compile_command
from drake_hds.errors import InputError, SimulationDivergedError


class _Parser(argparse.ArgumentParser):
    """Reports a usage error as one line (and exit code 2), like every other bad input."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


#: The exit codes of every command but ``sweep`` and ``tune`` (which document their own).
EXIT_CODES = (
    "exit codes: 0 done (simulate: and the task achieved); 1 done, not achieved (simulate: no "
    "success; analyse skill: a deadlock, cycle or tie; compile: a relation not realised; "
    "learn: a demonstrated order not realised or a fit not certified); 2 bad input, or a "
    "file that cannot be read or written; 3 the simulation diverged; 130 "
    "interrupted (Ctrl-C)."
)


def _add_exit_codes(parser: argparse.ArgumentParser) -> None:
    """Puts EXIT_CODES under the help of ``parser`` and of every sub-command below it."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                if name not in ("sweep", "tune"):
                    sub.epilog = EXIT_CODES
                _add_exit_codes(sub)


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="drake-hds",
        description="Robot skills from movement primitives and hierarchical dynamical systems.",
        epilog=EXIT_CODES,
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in (analyse, compile_command, learn, view, simulate, sweep, tune, render,
                    bench):
        command.add_parser(subparsers)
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

