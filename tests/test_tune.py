"""drake-hds tune: bad input as one line (exit 2) before anything is written; the score and
the held-out comparison on hand-made records; the draws (shared within a generation, new per
generation, held-out ones apart); and a tiny real tune, interrupted with Ctrl-C and resumed
without a trial run twice, its report, best.yaml and the refusal of other parameters."""

import json
import math
import re
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
import yaml

from drake_hds.cli import main
from drake_hds.errors import InputError
from drake_hds.scenario import resolve_skill_spec
from drake_hds.skills import load_skill_spec
from drake_hds.sweep.plan import Vary
from drake_hds.tune.plan import HELD_OUT_STREAM, START, make_tune_plan, population_size
from drake_hds.tune.report import (
    LIFT_WEIGHT,
    best_yaml,
    compare_held_out,
    fragment,
    score,
    set_lines,
)

#: Trials of a few seconds, as the sweep tests run them: 0.2 s simulated, no skill switched
#: on, no look-ahead (none succeeds; the tune's bookkeeping is what is tested).
SHORT = ["--set", "duration=0.2", "--set", "predictor.enabled=false", "--set",
         "activation_time=.inf"]
PUSH = ["--set", "disturbances=[{body: book, start: 0.1, duration: 0.05, force: [0, 1, 0]}]"]
VARY = ["--vary", "disturbances.0.start=uniform(0.05,0.15)"]
PARAMS = ["--param", "spec.skills.Frontal.w_p=1:6", "--param", "predictor.horizon=0.5:1.5"]


def tune_args(out, *extra, budget=6, held_out=1):
    return ["tune", "undisturbed", *SHORT, *PUSH, *VARY, *PARAMS,
            "--trials-per-candidate", "1", "--budget", str(budget), "--held-out",
            str(held_out), "--out", str(out), *extra]


def read_records(out) -> list[dict]:
    return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]


# -- Options ------------------------------------------------------------------------------


def test_population_size_is_hansens_default():
    # 4 + floor(3 ln n): 3 ln 2 = 2.08, 3 ln 3 = 3.30, 3 ln 5 = 4.83, 3 ln 10 = 6.91.
    assert [population_size(n) for n in (2, 3, 4, 5, 10)] == [6, 7, 8, 8, 10]


BAD_INPUT = [
    ("unknown-spec-key", ["--param", "spec.skills.Frontal.w_q=1:2"],
     "--param spec.skills.Frontal.w_q=1:2: spec.skills.Frontal.w_q does not take 1.0: "),
    ("unknown-scenario-key", ["--param", "predictor.horizn=1:2"],
     "--param predictor.horizn=1:2: predictor.horizn does not take 1.0: "),
    ("empty-range", ["--param", "predictor.collision_margin=2:2"],
     "--param predictor.collision_margin=2:2: expected LOW < HIGH (an empty range)"),
    ("non-numeric-bound", ["--param", "predictor.collision_margin=low:2"],
     "--param predictor.collision_margin=low:2: expected LOW:HIGH as two numbers, got 'low:2'"),
    ("not-a-range", ["--param", "predictor.collision_margin=2"],
     "--param predictor.collision_margin=2: expected KEY=LOW:HIGH, got '2'"),
    ("not-a-number-key", ["--param", "scene=1:2"],
     "--param scene=1:2: scene does not take 1.0: scene: expected a string, got 1.0"),
    ("corner-refused", ["--param", "activation_time=0.5:8"],
     "--param: every parameter at its HIGH gives a scenario that is refused: undisturbed trial "
     "0 (): activation_time: expected a time before the end of the run (duration 5 s)"),
    ("budget-below-a-generation",
     ["--param", "predictor.collision_margin=0.01:0.05", "--budget", "11"],
     "--budget 11: expected at least one generation, 6 candidates (4 + floor(3 ln 2) for 2 "
     "parameters) x 2 trials = 12 trials"),
    ("one-param", [],
     "--param: CMA-ES needs at least two parameters, got 1"),
    ("also-set", ["--param", "duration=1:2"], "--param duration=1:2: duration is also given "
     "with --set"),
    ("seed", ["--param", "predictor.collision_margin=0.01:0.05", "--seed", str(HELD_OUT_STREAM)],
     f"--seed: expected an integer from 0 to {HELD_OUT_STREAM - 1}, got {HELD_OUT_STREAM}"),
]


@pytest.mark.parametrize("extra, message", [case[1:] for case in BAD_INPUT],
                         ids=[case[0] for case in BAD_INPUT])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys, extra, message):
    out = tmp_path / "tune"
    args = ["tune", "undisturbed", "--set", "duration=5", "--param",
            "spec.skills.Frontal.w_p=1:6", "--trials-per-candidate", "2", "--held-out", "3",
            "--out", str(out), *extra]
    if "--budget" not in extra:
        args += ["--budget", "100"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("drake-hds: error: "), err
    assert message in err
    assert not out.exists()  # checked before anything is written


def test_start_values_are_the_specs_and_the_scenarios():
    plan = make_tune_plan("falling_book", params=[
        "spec.skills.Frontal.w_p=1:8", "spec.skills.Grasp-Box.w_c=0:8",
        "predictor.horizon=0.5:1.5"], vary=[], overrides=["spec.skills.Frontal.w_r=3.5"],
        seed=0, trials_per_candidate=2, budget=14, held_out=2)
    # Another way: the spec file as loaded, and the scenario's field.
    spec = load_skill_spec(resolve_skill_spec(plan.base))
    assert plan.start_values() == {"spec.skills.Frontal.w_p": spec.skills["Frontal"].w_p,
                                   "spec.skills.Grasp-Box.w_c": spec.skills["Grasp-Box"].w_c,
                                   "predictor.horizon": plan.base.predictor.horizon}
    assert (plan.population, plan.generations) == (7, 1)


def test_candidates_of_a_generation_share_draws_and_held_out_draws_are_apart():
    vary = ["disturbances.0.start=uniform(1.0,1.6)", "disturbances.0.force.1=normal(2.5,0.5)"]
    plan = make_tune_plan("falling_book", params=["spec.skills.Frontal.w_p=1:8",
                                                  "predictor.horizon=0.5:1.5"],
                          vary=vary, overrides=[], seed=7, trials_per_candidate=3, budget=36,
                          held_out=4)
    a = {"spec.skills.Frontal.w_p": 2.0, "predictor.horizon": 0.7}
    b = {"spec.skills.Frontal.w_p": 7.0, "predictor.horizon": 1.3}
    g0 = [plan.candidate_runs(0, 0, a), plan.candidate_runs(1, 0, b)]
    g1 = plan.candidate_runs(6, 1, a)
    assert [r.parameters for r in g0[0]] == [r.parameters for r in g0[1]]
    assert [r.index for r in g0[0]] == [0, 1, 2] and [r.index for r in g1] == [3, 4, 5]
    # The draws are sweep's: trial k of --seed, computed here from the distribution.
    key = "disturbances.0.start"
    assert [r.parameters[key] for r in g0[0] + g1] == \
        [Vary.parse(f"{key}=uniform(1.0,1.6)").draw(7, k)[0] for k in range(6)]
    # The candidate's parameters are in its scenario; its records say which candidate.
    assert "w_p=7.0" in " ".join(yaml.safe_load(g0[1][0].scenario_yaml)["spec_overrides"])
    assert g0[1][0].compare_value == {"candidate": 1} and g0[1][0].name == "c1-0"
    held = plan.held_out_runs(START, None) + plan.held_out_runs(3, b)
    assert [r.parameters for r in held[:4]] == [r.parameters for r in held[4:]]
    assert [r.parameters[key] for r in held[:4]] == \
        [Vary.parse(f"{key}=uniform(1.0,1.6)").draw(7 + HELD_OUT_STREAM, k)[0]
         for k in range(4)]
    tuning = {(k, r.parameters[k]) for g in range(plan.generations)
              for r in plan.candidate_runs(0, g, a) for k in r.parameters}
    assert not tuning & {(k, r.parameters[k]) for r in held for k in r.parameters}
    assert yaml.safe_load(held[0].scenario_yaml)["spec_overrides"] == []  # the start


# -- Score and comparison, on hand-made records --------------------------------------------


def _record(index: int, lift_time: float | None, *, error: bool = False) -> dict:
    record = {"index": index, "summary": {"success": lift_time is not None,
                                          "lift_time": lift_time}}
    if error:
        record["error"] = "RuntimeError: broke"
    return record


def test_score_is_the_success_rate_with_the_lift_time_as_tie_break():
    records = [_record(0, 5.0), _record(1, 6.0), _record(2, None), _record(3, 7.0)]
    assert score(records, 10.0) == pytest.approx(0.75 - LIFT_WEIGHT * 0.6, abs=1e-15)
    # An error is no success even with a summary that says success.
    records[0] = _record(0, 5.0, error=True)
    assert score(records, 10.0) == pytest.approx(0.5 - LIFT_WEIGHT * 0.65, abs=1e-15)
    assert score([_record(0, None)], 10.0) == 0.0
    # One more success in 1000 outweighs the slowest lifts.
    slow = [_record(k, 9.999) for k in range(501)] + [_record(k, None) for k in range(499)]
    fast = [_record(k, 0.0) for k in range(500)] + [_record(k, None) for k in range(500)]
    assert score(slow, 10.0) > score(fast, 10.0)
    with pytest.raises(ValueError, match="needs records"):
        score([], 10.0)


def _wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    # The Wilson interval as its two roots: (p - x)^2 = z^2 x (1 - x) / n.
    p, a = k / n, 1 + z * z / n
    b, c = -(2 * p + z * z / n), p * p
    d = math.sqrt(b * b - 4 * a * c)
    return (-b - d) / (2 * a), (-b + d) / (2 * a)


def test_held_out_comparison_gives_wilson_intervals_and_the_pairs():
    start = [_record(k, 5.0 if k < 5 else None) for k in range(20)]
    best = [_record(k, 4.0 if k >= 3 else None) for k in range(20)]
    result = compare_held_out(start, best)
    assert (result["start"]["successes"], result["best"]["successes"]) == (5, 17)
    for key, k in (("start", 5), ("best", 17)):
        assert result[key]["ci95"] == pytest.approx(_wilson(k, 20), abs=1e-12)
    assert result["apart"] and result["best_above"]
    # Draws 0-2: start only; 3-4: both; 5-19: best only.
    assert result["paired"] == {"best_only": 15, "start_only": 3, "both": 2, "neither": 0}
    close = compare_held_out(start, [_record(k, 4.0 if k < 8 else None) for k in range(20)])
    assert not close["apart"] and not close["best_above"]


def test_best_parameters_as_a_spec_fragment_and_set_lines():
    values = {"spec.skills.Frontal.w_p": 5.25, "spec.primitives.Lift.goal.0": 0.1,
              "spec.skills.Top.w_r": 3.0, "predictor.horizon": 1.125}
    assert fragment(values) == {"skills": {"Frontal": {"w_p": 5.25}, "Top": {"w_r": 3.0}}}
    assert set_lines(values) == ["spec.skills.Frontal.w_p=5.25", "spec.primitives.Lift.goal.0=0.1",
                                 "spec.skills.Top.w_r=3.0", "predictor.horizon=1.125"]
    text = best_yaml({"tune": {"scenario": "x"}, "best": {"number": 3,
                                                         "fragment": fragment(values)}})
    assert text.startswith("# ") and text.endswith("}\n") and text.count("\n") == 4
    assert yaml.safe_load(text) == fragment(values)


# -- A tiny real tune ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_tune(tmp_path_factory):
    """6 candidates (2 parameters) x 1 trial and 2 x 1 held-out runs on one worker,
    interrupted with Ctrl-C after 2 records and then run again to its end."""
    out = tmp_path_factory.mktemp("tune") / "tiny"
    command = [sys.executable, "-m", "drake_hds.cli", *tune_args(out, "--workers", "1")]
    # Ctrl-C as in a terminal (see test_sweep's): SIGINT's default handler in the child.
    tune = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while not (out / "trials.jsonl").is_file() or len(read_records(out)) < 2:
        assert tune.poll() is None, tune.communicate()
        time.sleep(0.1)
    tune.send_signal(signal.SIGINT)
    _, err = tune.communicate(timeout=120)
    kept = (out / "trials.jsonl").read_text()
    rerun = subprocess.run(command, capture_output=True, text=True, timeout=900)
    return out, command, err, tune.returncode, kept, rerun


@pytest.mark.slow
def test_ctrl_c_loses_nothing_and_the_same_command_goes_on(tiny_tune):
    out, _, err, code, kept, rerun = tiny_tune
    assert code == 130, err
    assert err.splitlines()[-1].startswith("drake-hds: interrupted: ")
    assert kept.endswith("\n") and 2 <= len(kept.splitlines()) < 8
    assert rerun.returncode == 0, rerun.stderr
    after = (out / "trials.jsonl").read_text()
    assert after.startswith(kept)  # nothing recorded before was run again
    records = read_records(out)
    keys = [(r["index"], json.dumps(r["compare"], sort_keys=True)) for r in records]
    assert len(keys) == len(set(keys)) == 8
    # The study went on: 6 candidates told in generation 0, none asked twice.
    with sqlite3.connect(out / "study.db") as db:
        states = db.execute("SELECT number, state FROM trials ORDER BY number").fetchall()
    told = [n for n, state in states if state == "COMPLETE"]
    failed = [n for n, state in states if state == "FAIL"]
    assert len(told) == 6 and len(states) == 6 + len(failed)
    assert sorted(r["compare"]["candidate"] for r in records if "candidate" in r["compare"]) \
        == told


@pytest.mark.slow
def test_the_report_best_yaml_and_held_out_draws(tiny_tune):
    out, *_ = tiny_tune
    report = json.loads((out / "report.json").read_text())
    assert [p["key"] for p in report["params"]] == ["spec.skills.Frontal.w_p",
                                                    "predictor.horizon"]
    assert report["optimiser"]["population"] == 6 and report["optimiser"]["generations"] == 1
    assert len(report["candidates"]) == 6 and report["tuning_trials"] == 6
    for c in report["candidates"]:
        assert 1 <= c["params"]["spec.skills.Frontal.w_p"] <= 6
        assert 0.5 <= c["params"]["predictor.horizon"] <= 1.5
        assert c["score"] == 0.0 and c["success"]["runs"] == 1  # no skill is switched on
    best = report["best"]
    assert best["number"] == min(c["number"] for c in report["candidates"])  # all tie
    assert report["start"]["params"] == {"spec.skills.Frontal.w_p": 4.0,
                                         "predictor.horizon": 1.0}
    held = report["held_out"]
    assert held["draws"] == 1 and held["seed"] == HELD_OUT_STREAM
    assert held["start"]["runs"] == held["best"]["runs"] == 1 and not held["apart"]
    fragment_text = (out / "best.yaml").read_text()
    w_p = best["params"]["spec.skills.Frontal.w_p"]
    assert yaml.safe_load(fragment_text) == {"skills": {"Frontal": {"w_p": w_p}}}
    markdown = (out / "report.md").read_text()
    assert f"--set spec.skills.Frontal.w_p={w_p!r}" in markdown
    assert "--set predictor.horizon=" in markdown
    assert "| candidate | generation | spec.skills.Frontal.w_p | predictor.horizon | success |" \
        in markdown
    # The held-out draws are none of the candidates'.
    records = read_records(out)
    drawn = [(r["parameters"]["disturbances.0.start"], r["parameters"]["random_seed"])
             for r in records]
    held_out = {d for d, r in zip(drawn, records, strict=True) if "held_out" in r["compare"]}
    tuning = {d for d, r in zip(drawn, records, strict=True) if "candidate" in r["compare"]}
    assert len(held_out) == 1 and len(tuning) == 1 and not held_out & tuning
    assert {r["compare"]["held_out"] for r in records if "held_out" in r["compare"]} == \
        {START, best["number"]}


@pytest.mark.slow
def test_a_finished_tune_reruns_nothing_and_refuses_other_parameters(tiny_tune, capsys):
    out, command, *_ = tiny_tune
    before = (out / "trials.jsonl").read_text()
    assert main(command[3:] + ["--no-progress"]) == 0
    assert (out / "trials.jsonl").read_text() == before
    assert main(tune_args(out, "--seed", "1")) == 2
    err = capsys.readouterr().err
    assert re.search(r"holds a tune with other parameters \(seed: 0 there, 1 now\)", err), err
    with pytest.raises(InputError, match="expected a number of draws >= 1"):
        make_tune_plan("undisturbed", params=PARAMS[1::2], vary=[], overrides=[], seed=0,
                       trials_per_candidate=1, budget=6, held_out=0)


def test_cma_es_samples_the_first_generation_and_goes_on_from_the_told_scores(tmp_path):
    from drake_hds.tune.search import box, open_study

    plan = make_tune_plan("undisturbed", params=PARAMS[1::2], vary=[], overrides=[], seed=3,
                          trials_per_candidate=1, budget=12, held_out=1)
    study = open_study(plan, tmp_path)  # as run_tune opens it
    first = [study.ask(fixed_distributions=box(plan)) for _ in range(plan.population)]
    # CMA-ES, not optuna's independent start-up sampling, drew every first candidate.
    frozen = study.get_trials(deepcopy=False)
    assert [t.system_attrs.get("cma:generation") for t in frozen] == [0] * 6
    for trial in first:  # a made-up score: the nearer w_p is to 5.5, the better
        study.tell(trial, -abs(trial.params["spec.skills.Frontal.w_p"] - 5.5))
    second = [study.ask(fixed_distributions=box(plan)) for _ in range(plan.population)]
    assert [study.get_trials(deepcopy=False)[t.number].system_attrs["cma:generation"]
            for t in second] == [1] * 6
    for trial in first + second:
        assert 1 <= trial.params["spec.skills.Frontal.w_p"] <= 6
        assert 0.5 <= trial.params["predictor.horizon"] <= 1.5
    # The told generation moved the mean towards the better w_p.
    mean = sum(t.params["spec.skills.Frontal.w_p"] for t in second) / 6
    assert abs(mean - 5.5) < abs(sum(t.params["spec.skills.Frontal.w_p"] for t in first) / 6
                                 - 5.5)
