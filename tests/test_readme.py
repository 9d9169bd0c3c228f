"""The README's command table: every command has an example, and every example runs.

The table's rows are ``| `drake-hds <command> ...` | what it does | `<example>` |``; each
example is run as written (with ``drake-hds`` the installed entry point) in an empty
directory, and must exit 0.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
ROW = re.compile(r"^\| `drake-hds (?P<command>[a-z]+)[^|]*` \|[^|]*\| `(?P<example>[^`]+)` \|$")


def _rows() -> list[tuple[str, str]]:
    rows = []
    for line in README.read_text().splitlines():
        match = ROW.match(line.replace("\\|", "/"))
        if match:
            rows.append((match["command"].split()[0], match["example"]))
    return rows


def test_every_command_has_an_example():
    import argparse

    from drake_hds.cli import make_parser

    (subcommands,) = [a for a in make_parser()._actions
                      if isinstance(a, argparse._SubParsersAction)]
    assert {command for command, _ in _rows()} == set(subcommands.choices)


@pytest.mark.slow
@pytest.mark.parametrize("command, example", _rows(), ids=[c for c, _ in _rows()])
def test_the_example_runs(tmp_path, command, example):
    words = shlex.split(example)
    assert words[0] == "drake-hds" and words[1] == command
    env = {**os.environ, "MPLBACKEND": "Agg"}
    result = subprocess.run([sys.executable, "-m", "drake_hds.cli", *words[1:]], cwd=tmp_path,
                            capture_output=True, text=True, env=env, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
