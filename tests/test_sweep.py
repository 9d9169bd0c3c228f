"""drake-hds sweep: trials drawn from (seed, index) alone, records written once per run by the
client (a killed worker or Ctrl-C loses nothing, a rerun completes the rest), the report, and
bad input as one line with exit code 2 before anything is started or written."""

import json
import logging
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest
from pydrake.common.yaml import yaml_dump_typed

from drake_hds.cli import main, make_parser
from drake_hds.errors import InputError
from drake_hds.scenario import load_scenario
from drake_hds.sweep.plan import Vary, make_plan, yaml_number
from drake_hds.sweep.records import TrialRecords
from drake_hds.sweep.report import (
    build_report,
    failure_cause,
    format_markdown,
    wilson_interval,
)

#: A trial of a few seconds: 0.2 s of simulated time, no look-ahead.
SHORT = ["--set", "duration=0.2", "--set", "predictor.enabled=false", "--set",
         "activation_time=.inf"]
#: One push whose start the sweeps vary through the list index.
PUSH = ["--set", "disturbances=[{body: book, start: 0.1, duration: 0.05, force: [0, 1, 0]}]"]
VARY = ["--vary", "disturbances.0.start=uniform(0.05,0.15)"]
#: Drops the numbers that differ between two runs of the same trial.
NOISE = ("wall_time", "real_time_factor")


def sweep_args(out, *extra, trials=2):
    return ["sweep", "undisturbed", "--trials", str(trials), *SHORT, *PUSH, *VARY,
            "--out", str(out), *extra]


def read_records(out) -> list[dict]:
    return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]


def comparable(record: dict) -> dict:
    summary = {k: v for k, v in (record["summary"] or {}).items() if k not in NOISE}
    return {"parameters": record["parameters"], "summary": summary,
            "error": record.get("error")}


# -- Keys, distributions and draws -------------------------------------------------------


def test_list_index_keys_in_set_and_their_errors():
    scenario = load_scenario("falling_book", [
        "disturbances=[{body: book}, !FrictionChange {body: book, mu: 0.2}]",
        "disturbances.0.start=1.3", "disturbances.0.force.1=7", "disturbances.1.mu=0.3",
    ])
    push, change = scenario.disturbances
    assert (push.start, push.force, change.mu) == (1.3, [0.0, 7.0, 0.0], 0.3)
    assert type(change).__name__ == "FrictionChange"  # the item's tag is kept
    for override, message in [
        ("disturbances.1.start=1", "disturbances: index 1 is out of range (the list has 1 item)"),
        ("disturbances.0.force.x=1", "disturbances[0].force: expected a list index, got 'x'"),
        ("q_arm_start.0=1", "q_arm_start: expected a list to index, got null"),
        ("disturbances.0.startx=1", "disturbances[0].startx: unknown key"),
    ]:
        with pytest.raises(InputError, match=re.escape(message)):
            load_scenario("falling_book", [override])


def test_draws_depend_on_seed_index_and_key_alone():
    uniform = Vary.parse("disturbances.0.start=uniform(1.0,1.4)")
    choice = Vary.parse("disturbances.0.force=choice([0, 6, 0], [0,-6,0], [6,0,0])")
    assert choice.items == ("[0, 6, 0]", "[0,-6,0]", "[6,0,0]")
    assert uniform.draw(0, 3) == uniform.draw(0, 3)
    assert len({uniform.draw(0, k)[0] for k in range(20)}) == 20
    assert all(1.0 <= uniform.draw(0, k)[0] < 1.4 for k in range(20))
    assert uniform.draw(0, 3) != uniform.draw(1, 3)
    # Neither the other --vary options nor their order nor --trials change a trial's values.
    args = dict(overrides=[], seed=7, compare=None)
    one = make_plan("falling_book", trials=4, vary=[uniform.text], **args)
    both = make_plan("falling_book", trials=9, vary=[choice.text, uniform.text], **args)
    for k in range(4):
        a, b = one.run(k).parameters, both.run(k).parameters
        assert a[uniform.key] == b[uniform.key] and a["random_seed"] == b["random_seed"]
        assert b[choice.key] in ([0, 6, 0], [0, -6, 0], [6, 0, 0])
    # A random_seed given with --set is every trial's.
    fixed = make_plan("falling_book", trials=2, vary=[uniform.text], overrides=["random_seed=5"],
                      seed=0, compare=None)
    assert "random_seed" not in fixed.run(1).parameters
    assert "random_seed: 5" in fixed.run(1).scenario_yaml


@pytest.mark.parametrize("x", [0.1, 1e-05, -2.5e-12, 1e22, 3.0])
def test_drawn_numbers_read_back_exactly(x):
    assert load_scenario("undisturbed", [f"activation_time={yaml_number(abs(x))}",
                                         "duration=1e30"]).activation_time == abs(x)


def test_trial_prints_a_simulate_command_of_the_same_scenario(capsys):
    args = ["sweep", "falling_book", "--trials", "5", "--seed", "3", *SHORT,
            "--vary", "disturbances.0.start=uniform(1.0,1.4)",
            "--vary", "scene=choice(book_upright,book_flat)",
            "--compare", "controller.joint_damping=10,12"]
    assert main([*args, "--trial", "4"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2  # one per --compare value
    plan = make_plan("falling_book", trials=5, seed=3, overrides=SHORT[1::2],
                     vary=["disturbances.0.start=uniform(1.0,1.4)",
                           "scene=choice(book_upright,book_flat)"],
                     compare="controller.joint_damping=10,12")
    for j, line in enumerate(lines):
        words = shlex.split(line)
        assert words[:3] == ["drake-hds", "simulate", "falling_book"]
        simulate = make_parser().parse_args(words[1:])
        scenario = load_scenario(simulate.scenario, simulate.overrides)
        assert yaml_dump_typed(scenario) == plan.run(4, j).scenario_yaml
    assert main([*args, "--trial", "5"]) == 2
    assert "--trial 5: expected a trial index from 0 to 4" in capsys.readouterr().err


# -- Bad input ------------------------------------------------------------------------------


#: (test id, the options after the scenario, a part of the one error line).
BAD_INPUT = [
    ("unknown-key", ["--vary", "activation_timex=uniform(1,2)"],
     "--vary activation_timex=uniform(1,2): trial 0 (activation_timex="),
    ("uniform-one-number", ["--vary", "activation_time=uniform(1)"],
     "--vary activation_time=uniform(1): expected uniform(a, b) with 2 finite numbers, got '1'"),
    ("unknown-distribution", ["--vary", "activation_time=foo(1,2)"],
     "--vary activation_time=foo(1,2): unknown distribution 'foo'"),
    ("uniform-a-not-below-b", ["--vary", "activation_time=uniform(2,1)"],
     "expected uniform(a,b) with a < b"),
    ("normal-zero-sigma", ["--vary", "activation_time=normal(1,0)"],
     "expected normal(m,s) with s > 0"),
    ("empty-choice", ["--vary", "activation_time=choice()"],
     "expected values separated by commas"),
    ("no-distribution", ["--vary", "activation_time"],
     "--vary activation_time: expected KEY=uniform(a,b)"),
    ("index-out-of-range", ["--vary", "disturbances.3.start=uniform(1,2)"],
     "disturbances: index 3 is out of range (the list has 0 items)"),
    ("unknown-scene", ["--compare", "scene=book_upright,nope"],
     "undisturbed trial 0 (scene=nope): scene: expected one of ['book_flat', "),
    ("zero-trials", ["--trials", "0"], "--trials: expected a number of trials >= 1, got 0"),
    ("zero-workers", ["--workers", "0"], "--workers: expected a number of workers >= 1, got 0"),
    ("negative-seed", ["--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
    ("compare-one-value", ["--compare", "activation_time=1"], "expected at least two values"),
    ("compare-same-scenario", ["--compare", "activation_time=1,1.0"],
     "1 and 1.0 give the same scenario"),
    ("vary-and-set", ["--vary", "activation_time=uniform(1,2)", "--set", "activation_time=3"],
     "activation_time is also given with --set"),
    ("vary-and-compare",
     ["--vary", "activation_time=uniform(1,2)", "--compare", "activation_time=1,2"],
     "activation_time is varied or compared twice"),
    # Trials 0 to 3 draw a time >= 0; trial 4 is the first that fails.
    ("later-trial-invalid", ["--trials", "6", "--vary", "activation_time=uniform(-0.5,1)"],
     "undisturbed trial 4 (activation_time=-0.14910904664458896): activation_time: expected a "
     "finite number >= 0"),
]


@pytest.mark.parametrize("extra, message", [case[1:] for case in BAD_INPUT],
                         ids=[case[0] for case in BAD_INPUT])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys, extra, message):
    out = tmp_path / "sweep"
    # Nothing runs: a duration that any activation_time drawn here comes before.
    args = ["sweep", "undisturbed", "--set", "duration=5", "--set", "predictor.enabled=false",
            "--out", str(out), *extra]
    if "--trials" not in extra:
        args += ["--trials", "2"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("drake-hds: error: "), err
    assert message in err
    assert not out.exists()  # checked before anything is written


def test_unreachable_scheduler_is_an_error_within_10_s(tmp_path, capsys):
    out = tmp_path / "sweep"
    start = time.perf_counter()
    assert main(sweep_args(out, "--scheduler", "tcp://127.0.0.1:9", "--no-progress")) == 2
    assert time.perf_counter() - start < 10.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--scheduler tcp://127.0.0.1:9: no scheduler answered within 5 s" in err
    assert not out.exists()


# -- Records and report, without a cluster ------------------------------------------------


def test_records_keep_one_per_run_and_cut_a_torn_last_line(tmp_path):
    path = tmp_path / "trials.jsonl"
    first = {"index": 0, "compare": True, "parameters": {}, "summary": None}
    path.write_text(json.dumps(first) + "\n" + json.dumps({**first, "error": "x"}) + "\n"
                    + json.dumps({**first, "index": 1})[:20])
    records = TrialRecords(path)
    assert len(records) == 1 and "error" not in next(iter(records.records.values()))
    with records.open() as appender:
        assert not appender.append({**first, "summary": {"success": True}})
        assert appender.append({**first, "compare": False})
    # The torn line is gone, the new record follows the two whole lines.
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and json.loads(lines[-1])["compare"] is False
    assert len(TrialRecords(path)) == 2


def test_records_opened_again_keep_what_the_last_opening_appended(tmp_path):
    # tune appends a generation at a time through one TrialRecords: a later opening cuts
    # only a torn line, never the records appended since the file was read.
    path = tmp_path / "trials.jsonl"
    records = TrialRecords(path)
    for index in range(3):
        with records.open() as appender:
            assert appender.append({"index": index, "parameters": {}, "summary": None})
    assert [json.loads(line)["index"] for line in path.read_text().splitlines()] == [0, 1, 2]
    assert len(TrialRecords(path)) == 3


def summary(**fields):
    base = {"success": False, "skill": None, "lift_time": None, "left_table": None,
            "dropped": False, "reaction_time": None, "final_object_height": 0.0,
            "fingers_in_contact": []}
    return {**base, **fields}


def test_failure_causes_and_wilson_interval():
    ok = summary(success=True, lift_time=3.0, final_object_height=0.2, skill="Frontal")
    assert failure_cause({"summary": ok}) is None
    diverged = "SimulationDivergedError: t = 1.2345 s: the simulation stopped in Drake: SAP " \
               "solver failed to converge at all"
    assert failure_cause({"summary": None, "error": diverged}) == \
        "error: SimulationDivergedError: the simulation stopped in Drake: SAP solver failed"
    assert failure_cause({"summary": summary(left_table=2.0, dropped=True)}) == "left table"
    assert failure_cause({"summary": summary(dropped=True)}) == "dropped"
    assert failure_cause({"summary": summary()}) == "not lifted"
    assert failure_cause({"summary": summary(lift_time=3.0, final_object_height=0.05)}) == \
        "lifted too low"
    assert failure_cause({"summary": summary(lift_time=3.0, final_object_height=0.2,
                                             fingers_in_contact=["1"])}) == "not grasped"
    low, high = wilson_interval(6, 8)
    assert (round(low, 3), round(high, 3)) == (0.409, 0.929)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    assert wilson_interval(0, 0) is None


def test_report_bins_each_varied_key_per_compared_value():
    plan = make_plan("falling_book", trials=10, overrides=[], seed=0,
                     vary=["disturbances.0.start=uniform(1.0,1.5)",
                           "scene=choice(book_upright,book_flat)"],
                     compare="controller.joint_damping=10,12")
    records = []
    for run in plan.runs():
        start = run.parameters["disturbances.0.start"]
        done = summary(success=True, lift_time=start + 2, reaction_time=0.3,
                       final_object_height=0.2, skill="Top")
        records.append({"index": run.index, "compare": run.compare_value,
                        "parameters": run.parameters,
                        "summary": done if start < 1.25 or run.compare == 1 else summary()})
    report = build_report(plan, records)
    left, right = report["columns"]
    assert (left["label"], right["label"]) == ("controller.joint_damping=10",
                                               "controller.joint_damping=12")
    assert right["success"]["rate"] == 1.0 and left["success"]["runs"] == 10
    starts = left["by_key"]["disturbances.0.start"]
    assert [b["bin"] for b in starts][0] == "[1, 1.1)" and starts[-1]["bin"].endswith("]")
    assert sum(b["runs"] for b in starts) == 10
    assert starts[0]["rate"] in (1.0, None) and starts[-1]["rate"] in (0.0, None)
    scenes = {b["bin"]: b["runs"] for b in left["by_key"]["scene"]}
    assert sum(scenes.values()) == 10 and set(scenes) == {"book_upright", "book_flat"}
    assert left["failures"] == {"not lifted": 10 - left["success"]["successes"]}
    assert right["reaction_time"]["median"] == 0.3


def test_report_counts_the_runs_that_touched_an_obstacle():
    plan = make_plan("obstacle", trials=3, overrides=[], seed=0,
                     vary=["objects.book.position_noise=uniform(0,0.02)"],
                     compare="coordinator=activation_dynamics,behaviour_tree")
    records = [{"index": run.index, "compare": run.compare_value, "parameters": run.parameters,
                "summary": summary(robot_obstacle_contact=(2.5 if run.compare and run.index
                                                           else None))}
               for run in plan.runs()]
    records.append({**records[-1], "summary": None, "error": "RuntimeError: boom"})
    left, right = build_report(plan, records)["columns"]
    assert left["obstacle_contacts"] == {"runs": 3, "touched": 0}
    assert right["obstacle_contacts"] == {"runs": 3, "touched": 2}
    assert "| runs touching an obstacle | 0/3 | 2/3 |" in format_markdown(
        build_report(plan, records))
    plain = build_report(plan, [{**r, "summary": summary()} for r in records[:6]])
    assert "touching" not in format_markdown(plain)


# -- Sweeps on a cluster ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """2 trials of undisturbed with a varied push start, each run in the upright book's
    scene and in a scene file without models (--compare): a run that raises in the worker
    (the client checks only that the file exists). On one local worker."""
    root = tmp_path_factory.mktemp("sweep")
    (root / "empty.dmd.yaml").write_text("directives: []\n")
    out = root / "one"
    args = sweep_args(out, "--workers", "1", "--compare",
                      f"scene=book_upright,{root / 'empty.dmd.yaml'}")
    assert main(args) == 0
    return out, args


def test_small_sweep_writes_a_record_per_run_and_a_report(small_sweep, capsys):
    out, args = small_sweep
    empty = args[-1].split(",")[1]
    records = read_records(out)
    assert sorted((r["index"], r["compare"]) for r in records) == \
        sorted([(0, "book_upright"), (0, empty), (1, "book_upright"), (1, empty)])
    for r in records:
        # A trial's values are the same for every compared value.
        assert r["parameters"] == next(o["parameters"] for o in records
                                       if o["index"] == r["index"])
        if r["compare"] == "book_upright":
            assert r["summary"]["sim_time"] == pytest.approx(0.2) and "error" not in r
            trial_dir = out / "trials" / f"{r['index']}-0"
            # A trial keeps its summary and signals; its figures only with --figures.
            assert (trial_dir / "summary.json").is_file()
            assert (trial_dir / "signals.npz").is_file()
            assert not list(trial_dir.glob("*.png")) and not (trial_dir / "diagram.dot").exists()
        else:  # the run raised in the worker: a record with the error, the sweep went on
            assert r["summary"] is None
            assert r["error"] == f"InputError: scene: {empty}: expected a model instance " \
                                 f"named 'arm'"
    report = json.loads((out / "report.json").read_text())
    upright, broken = report["columns"]
    assert upright["label"] == "scene=book_upright" and upright["success"]["runs"] == 2
    assert upright["failures"] == {"not lifted": 2} and broken["errors"] == 2
    assert list(broken["failures"]) == [f"error: InputError: scene: {empty}: expected a "
                                        f"model instance named 'arm'"]
    assert "| success | 0/2 (0%) [0%, 66%] | 0/2 (0%) [0%, 66%] |" in \
        (out / "report.md").read_text()
    assert all((out / f).is_file() for f in report["figures"])
    assert "success_by_disturbances.0.start.png" in report["figures"]
    # The same command again runs nothing; other parameters into the same --out are refused.
    before = (out / "trials.jsonl").read_text()
    capsys.readouterr()
    assert main(args) == 0
    assert "4 runs, 4 recorded, running 0" in capsys.readouterr().err
    assert (out / "trials.jsonl").read_text() == before
    assert main([*args[:-2], "--seed", "1"]) == 2
    assert "holds a sweep with other parameters (seed: 0 there, 1 now)" in \
        capsys.readouterr().err
    # Fewer trials are refused; more extend the sweep (in a copy, the fixture is shared).
    k = args.index("--trials") + 1
    assert main([*args[:k], "1", *args[k + 1:]]) == 2
    assert "(trials: 2 there, 1 now)" in capsys.readouterr().err
    extended = out.parent / "extended"
    shutil.copytree(out, extended)
    more = [str(extended) if a == str(out) else a for a in [*args[:k], "3", *args[k + 1:]]]
    assert main(more) == 0
    assert "6 runs, 4 recorded, running 2" in capsys.readouterr().err
    assert (extended / "trials.jsonl").read_text().startswith(before)
    assert json.loads((extended / "sweep.json").read_text())["trials"] == 3


def test_two_workers_give_the_same_records(small_sweep, tmp_path):
    out, args = small_sweep
    other = tmp_path / "two"
    args = [other if a == str(out) else a for a in args]
    args[args.index("--workers") + 1] = "2"
    assert main([str(a) for a in args]) == 0
    one = {(r["index"], r["compare"]): comparable(r) for r in read_records(out)}
    two = {(r["index"], r["compare"]): comparable(r) for r in read_records(other)}
    assert one == two


@pytest.mark.slow
def test_a_killed_worker_loses_no_trial_and_doubles_none(tmp_path):
    from dask.distributed import Client, LocalCluster

    out = tmp_path / "sweep"
    hit = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:

        def kill_a_busy_worker():
            while not (out / "trials.jsonl").is_file() or not read_records(out):
                time.sleep(0.1)
            busy = [w for w, keys in client.processing().items() if keys]
            os.kill(client.run(os.getpid)[busy[0]], signal.SIGKILL)
            for _ in range(100):  # the scheduler marks the tasks it lost with the worker
                lost = client.run_on_scheduler(
                    lambda dask_scheduler: [k for k, t in dask_scheduler.tasks.items()
                                            if t.suspicious])
                if lost:
                    hit["tasks"] = lost
                    return
                time.sleep(0.1)

        killer = threading.Thread(target=kill_a_busy_worker)
        killer.start()
        code = main(sweep_args(out, "--scheduler", cluster.scheduler_address, "--no-progress",
                               trials=6))
        killer.join()
    assert code == 0
    assert hit["tasks"], "the kill should hit a worker with a trial"
    records = read_records(out)
    assert sorted(r["index"] for r in records) == list(range(6))
    assert not any("error" in r for r in records)


@pytest.mark.slow
def test_ctrl_c_keeps_the_records_and_a_rerun_runs_only_the_rest(tmp_path):
    out = tmp_path / "sweep"
    # Enough trials that the sweep is still running when the interrupt arrives, even on a
    # loaded machine where this loop polls slowly.
    trials = 16
    command = [sys.executable, "-m", "drake_hds.cli",
               *sweep_args(out, "--workers", "2", trials=trials)]
    # Ctrl-C as in a terminal: a test run started in the background (e.g. `pytest &`)
    # passes SIGINT on ignored, and Python then raises no KeyboardInterrupt.
    sweep = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while not (out / "trials.jsonl").is_file() or len(read_records(out)) < 2:
        assert sweep.poll() is None, sweep.communicate()
        time.sleep(0.1)
    sweep.send_signal(signal.SIGINT)
    _, err = sweep.communicate(timeout=60)
    assert sweep.returncode == 130, err
    assert "drake-hds: interrupted:" in err.splitlines()[-1]
    kept = (out / "trials.jsonl").read_text()
    assert kept.endswith("\n")
    done = len(kept.splitlines())
    assert 2 <= done < trials
    rerun = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{trials} runs, {done} recorded, running {trials - done}" in rerun.stderr
    after = (out / "trials.jsonl").read_text()
    assert after.startswith(kept)
    assert sorted(r["index"] for r in read_records(out)) == list(range(trials))
    assert (out / "report.md").is_file()
