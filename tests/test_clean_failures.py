"""Bad input, unwritable outputs, Ctrl-C and divergence end every command cleanly: one line on
stderr and the documented exit code (``drake_hds.cli.EXIT_CODES``), and ``--out`` holds a
whole run, never a mixture of two."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drake_hds._io import MANIFEST, staged_directory
from drake_hds.cli import EXIT_CODES, main, make_parser
from drake_hds.outputs.diagram_graph import GRAPHVIZ_HINT


def _drake_hds(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "drake_hds.cli", *map(str, args)],
                          capture_output=True, text=True, check=False, timeout=600, **kwargs)


def _lines(stderr: str) -> list[str]:
    return [line for line in stderr.strip().splitlines() if line != GRAPHVIZ_HINT]


@pytest.mark.parametrize("overrides, message", [
    (["activation_time=6"], "activation_time: expected a time before the end of the run "
                            "(duration 6 s), or .inf for a root that is never activated"),
    (["disturbances=[{body: book, start: 1.0}]"],
     "disturbances[0].force: expected a force or a torque that is not zero"),
])
def test_bad_scenario_values_are_one_line_and_exit_2(capsys, overrides, message):
    args = ["simulate", "undisturbed", "--no-progress"]
    for override in overrides:
        args += ["--set", override]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_a_duplicate_yaml_key_is_an_error_naming_it(tmp_path, capsys):
    scenario = tmp_path / "twice.yaml"
    scenario.write_text("name: twice\nduration: 2\npredictor:\n  period: 0.1\n  period: 0.2\n")
    assert main(["simulate", str(scenario), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err == (f"drake-hds: error: {scenario}: predictor.period: the key is given twice "
                   f"(again on line 5)\n")


def test_bench_profile_takes_positive_counts_only(capsys):
    assert main(["bench", "--profile", "-1"]) == 2
    assert "--profile: expected a number of functions >= 0, got -1" in capsys.readouterr().err


def test_an_output_that_cannot_be_written_is_one_line_and_exit_2(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory\n")
    assert main(["analyse", "neuron", "--json", str(blocker / "out.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(blocker) in err, err
    result = _drake_hds("simulate", "undisturbed", "--set", "duration=0.6", "--no-progress",
                        "--out", blocker / "run")
    assert result.returncode == 2, result.stderr
    lines = _lines(result.stderr)
    assert len(lines) == 1 and lines[0].startswith("drake-hds: error: ") \
        and str(blocker) in lines[0], result.stderr


def test_every_help_gives_the_exit_codes():
    def parsers(parser):
        yield parser
        for action in parser._actions:
            if hasattr(action, "choices") and isinstance(action.choices, dict):
                for sub in action.choices.values():
                    yield from parsers(sub)

    for parser in parsers(make_parser()):
        text = parser.format_help()
        if parser.prog.endswith(" sweep"):
            assert "Exit codes: 0 every run recorded" in text
        elif parser.prog.endswith(" tune"):
            assert "Exit codes: 0 the tune done" in text and "130 interrupted" in text
        else:
            assert parser.epilog == EXIT_CODES, parser.prog
            assert "130 interrupted" in " ".join(text.split()), parser.prog


def test_progress_is_shown_in_tenths_when_stderr_is_not_a_terminal(tmp_path):
    result = _drake_hds("simulate", "undisturbed", "--set", "duration=0.6", "--set",
                        "predictor.enabled=false", "--out", tmp_path / "run")
    lines = [line for line in _lines(result.stderr) if line.startswith("simulate: ")]
    assert [line.split("%")[0] for line in lines] == [f"simulate: {p}" for p in
                                                       range(10, 101, 10)], result.stderr


def test_a_rerun_replaces_the_previous_runs_files_and_keeps_the_users(tmp_path):
    out = tmp_path / "run"
    with staged_directory(out) as stage:
        (stage / "summary.json").write_text("{}")
        (stage / "activations.png").write_text("old figure")
    (out / "notes.txt").write_text("mine")
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST, "activations.png", "notes.txt", "summary.json"]
    with staged_directory(out) as stage:
        (stage / "summary.json").write_text('{"new": true}')
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "notes.txt", "summary.json"]
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "summary.json").read_text()) == {"new": True}
    with pytest.raises(KeyboardInterrupt), staged_directory(out) as stage:
        (stage / "summary.json").write_text('{"newer": true}')
        raise KeyboardInterrupt
    assert json.loads((out / "summary.json").read_text()) == {"new": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.slow
def test_ctrl_c_during_simulate_is_one_line_exit_130_and_keeps_the_previous_run(tmp_path):
    """SIGINT while the simulation runs: "drake-hds: interrupted", exit 130; --out still
    holds the previous run, whole, and no staged files are left beside it."""
    out = tmp_path / "run"
    with staged_directory(out) as stage:
        (stage / "summary.json").write_text('{"previous": true}')
        (stage / "Frontal.png").write_text("previous figure")
    before = {p.name: p.read_text() for p in out.iterdir()}
    # Ctrl-C as in a terminal: SIGINT's default handler in the child. A test run started in
    # the background (e.g. `.ci/run &`) passes SIGINT on ignored, Python then keeps it
    # ignored (as for any background command), and the run would go on to its end.
    process = subprocess.Popen(
        [sys.executable, "-m", "drake_hds.cli", "simulate", "undisturbed", "--out", str(out),
         "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not any(p.name.startswith(".run.new-") for p in tmp_path.iterdir()):
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.1)
    time.sleep(1.0)  # into the simulation
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert _lines(stderr) == ["drake-hds: interrupted"], stderr
    assert {p.name: p.read_text() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_render_names_a_missing_spec_and_finds_shipped_ones_from_anywhere(tmp_path):
    missing = _drake_hds("render", "no_such_spec.yaml", "--out", tmp_path / "g.dot",
                         cwd=tmp_path)
    assert missing.returncode == 2
    assert _lines(missing.stderr) == [
        f"drake-hds: error: SPEC no_such_spec.yaml: expected a skill spec file in "
        f"{Path(__file__).resolve().parents[1] / 'diagrams'} or a path, got "
        f"'no_such_spec.yaml'"], missing.stderr
    found = _drake_hds("render", "grasp_box.yaml", "--out", tmp_path / "g.dot", cwd=tmp_path)
    assert found.returncode == 0, found.stderr
    assert f"wrote {tmp_path / 'g.dot'}" in found.stdout


def test_a_task_gain_for_no_task_of_the_spec_is_one_line_naming_the_key():
    from drake_hds.errors import InputError
    from drake_hds.scenario import build_scenario_diagram, load_scenario

    scenario = load_scenario("undisturbed", ["controller.task_gains={Lift: 300}"])
    with pytest.raises(InputError, match=r"^controller\.task_gains: expected tasks of .*"
                                         r"grasp_box\.yaml \(Pre-Grasp\.position, .*\), got "
                                         r"\['Lift'\]$"):
        build_scenario_diagram(scenario, log_signals=False)
