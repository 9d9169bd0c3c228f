"""The stage walk and margins of `drake-hds analyse skill` (drake_hds.skills.analysis).

Expected values come from elsewhere: the Table I order from the paper (Section IV, Fig. 5) and
the documented orders of diagrams/grasp_box.yaml; stimuli recomputed from Eq. 5-10 with numpy;
the fixed points checked against the neuron equation and their eigenvalues against the
closed-form Jacobian; the folds from the dense scan, not the MathematicalProgram; the order of
"on" events against one physics simulation (slow).
"""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_hds.cli import main
from drake_hds.neural import ActivationDynamicsParams
from drake_hds.neural.analysis import NeuronParams, bifurcation_stimuli_by_scan
from drake_hds.skills import load_skill_spec
from drake_hds.skills.analysis import analyse_competition, walk_sequence
from drake_hds.skills.report import order_disagreements

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "diagrams" / "grasp_box.yaml"

#: The orders of "on" events that the paper (Table I, Fig. 5) and the comments of
#: diagrams/grasp_box.yaml give; children in one inner list start together.
DOCUMENTED_ORDER = {
    "Frontal": [["Pre-Grasp", "Fingers-Open"], ["Grasp"], ["Fingers-Close"], ["Lift"]],
    "Top": [["Top-Pre-Grasp"], ["Top-Grasp"], ["Fingers-Close"], ["Top-Lift"]],
    "Slide-and-Grasp": [["Slide-Approach"], ["Slide-Grasp"], ["Fingers-Close"], ["Slide-Push"],
                        ["Slide-Lift"]],
}
S_LOWER, S_UPPER = bifurcation_stimuli_by_scan(NeuronParams())


@pytest.fixture(scope="module")
def spec():
    return load_skill_spec(SPEC)


@pytest.fixture(scope="module")
def walks(spec):
    return {name: walk_sequence(spec.skills[name], name=name) for name in DOCUMENTED_ORDER}


def _edited(params, *, W_i=None, W_g=None):
    """A copy of ``params`` with entries {(row, column): value} of W_i and W_g replaced."""
    Wi = [list(row) for row in params.W_i]
    Wg = [list(row) for row in params.W_g]
    for (i, j), w in (W_i or {}).items():
        Wi[i][j] = w
    for (i, j), w in (W_g or {}).items():
        Wg[i][j] = w
    return dataclasses.replace(params, W_i=Wi, W_g=Wg)


def _grouped_first_on(analysis):
    """Children grouped by the stage at which they first are on, in stage order."""
    first = analysis.first_on_stage
    return [sorted(c for c in first if first[c] == k) for k in sorted(set(first.values()))]


def test_frontal_predicts_the_table_i_order(walks):
    frontal = walks["Frontal"]
    assert frontal.outcome == "complete" and not frontal.deadlock and not frontal.problems
    on = [set(stage.on) for stage in frontal.stages]
    # Pre-Grasp and Open; Grasp (Pre-Grasp off); Close with Grasp (Open off); Lift with Close
    # (Grasp off); then nothing changes.
    assert on == [
        {"Pre-Grasp", "Fingers-Open"},
        {"Grasp", "Fingers-Open"},
        {"Grasp", "Fingers-Close"},
        {"Fingers-Close", "Lift"},
        {"Fingers-Close", "Lift"},
    ]
    events = [(e.stage, e.child, e.event) for e in frontal.predicted_order]
    assert set(events[:2]) == {(0, "Pre-Grasp", "on"), (0, "Fingers-Open", "on")}
    assert events[2:] == [
        (1, "Grasp", "on"), (1, "Pre-Grasp", "off"),
        (2, "Fingers-Close", "on"), (2, "Fingers-Open", "off"),
        (3, "Lift", "on"), (3, "Grasp", "off"),
    ]
    assert all(stage.fixed_point.stable for stage in frontal.stages)


@pytest.mark.parametrize("name", list(DOCUMENTED_ORDER))
def test_every_sequence_skill_follows_its_documented_order_with_positive_margins(walks, name):
    analysis = walks[name]
    assert analysis.outcome == "complete" and not analysis.problems
    assert _grouped_first_on(analysis) == [sorted(g) for g in DOCUMENTED_ORDER[name]]
    stage, child, margin = analysis.smallest_margin
    assert margin > 0
    # The smallest margin is that of a child waiting for one goal with -1.5 (Table I): its
    # stimulus is w_e - 1.5 = 0.5, its margin s_upper - 0.5.
    assert margin == pytest.approx(S_UPPER - 0.5, abs=1e-3)


@pytest.mark.parametrize("name", list(DOCUMENTED_ORDER))
def test_stages_agree_with_eq_5_to_10_and_the_neuron_equation(spec, walks, name):
    p = spec.skills[name]
    W_i = np.array(p.W_i)
    W_off = W_i - np.diag(np.diag(W_i))
    W_g = np.array(p.W_g)
    tau = np.broadcast_to(np.array(p.tau), (len(p.children),))
    for stage in walks[name].stages:
        u = stage.fixed_point.u
        f = 1.0 / (1.0 + np.exp(-p.beta * u))
        s = p.w_e * 1.0 + W_off @ f + W_g @ stage.goal_distance  # r = 1, p = 0, c = 0
        np.testing.assert_allclose(stage.stimulus, s, atol=1e-9)
        np.testing.assert_allclose(stage.activation, f, atol=1e-12)
        # A fixed point of Eq. 3: -u - kappa u^3 + h + w0 f(u) + s = 0.
        np.testing.assert_allclose(-u + p.h + p.w0 * f + s, 0.0, atol=1e-8)
        # Stability against the closed-form Jacobian of the potentials:
        # d(du_i/dt)/du_k = (-delta_ik + W_i[i, k] f'(u_k)) / tau_i (the c states decouple).
        J = (-np.eye(len(u)) + W_i * (p.beta * f * (1 - f))[None, :]) / tau[:, None]
        for lam in np.linalg.eigvals(J):
            assert np.min(np.abs(stage.fixed_point.eigenvalues - lam)) < 1e-6, lam
        # Margins: to s_lower for a child on, to s_upper for one off (folds from the scan).
        on = f > 0.5
        expected_margin = np.where(on, s - S_LOWER, S_UPPER - s)
        got_margin = np.array([stage.margins[c] for c in p.children])
        np.testing.assert_allclose(got_margin, expected_margin, atol=1e-4)
        assert stage.on == tuple(c for c, b in zip(p.children, on, strict=True) if b)


def test_latched_goals_let_slide_grasp_come_back_during_the_lift(spec, walks):
    latched = walk_sequence(spec.skills["Slide-and-Grasp"], goal_memory="latched")
    last = latched.stages[-1]
    assert "Slide-Grasp" in last.on and "Slide-Lift" in last.on
    assert "Slide-Grasp" not in walks["Slide-and-Grasp"].stages[-1].on


def test_grasp_without_its_goal_coupling_deadlocks_at_stage_0(spec):
    # Grasp no longer waits for Pre-Grasp and Open: it starts at once, Pre-Grasp never runs.
    frontal = _edited(spec.skills["Frontal"], W_g={(1, 0): 0.0, (1, 2): 0.0})
    analysis = walk_sequence(frontal, name="Frontal")
    assert analysis.outcome == "deadlock" and analysis.deadlock
    assert analysis.never_on == ("Pre-Grasp",)
    assert set(analysis.stages[0].on) == {"Grasp", "Fingers-Open"}
    assert analysis.goes_wrong_at == 0
    (problem,) = [q for q in analysis.problems if q.child == "Pre-Grasp"]
    assert (problem.stage, problem.kind, problem.involved) == (0, "held_off", ("Grasp",))
    assert "held off by Grasp" in problem.message


def test_a_chain_waiting_for_a_goal_never_reached_deadlocks(spec):
    # Fingers-Close is held off by Pre-Grasp, and Pre-Grasp is no longer switched off: Close
    # never starts, and Lift waits for Close's goal for ever.
    frontal = _edited(spec.skills["Frontal"], W_i={(0, 1): 0.0})
    analysis = walk_sequence(frontal, name="Frontal")
    assert analysis.deadlock and set(analysis.never_on) == {"Fingers-Close", "Lift"}
    kinds = {q.child: (q.stage, q.kind) for q in analysis.problems}
    assert kinds["Fingers-Close"] == (2, "held_off")
    assert kinds["Lift"][1] == "waiting"
    assert "Fingers-Close never comes on" in next(
        q.message for q in analysis.problems if q.child == "Lift")


@pytest.mark.parametrize(
    "edit, stage, child, kind",
    [
        # Close excited by Grasp's goal distance instead of waiting for it: it starts first.
        ({"W_g": {(3, 1): +1.5}}, 0, "Fingers-Close", "early_start"),
        # Grasp excites Pre-Grasp instead of switching it off: Pre-Grasp stays on.
        ({"W_i": {(0, 1): +4.0}}, 1, "Pre-Grasp", "excitation"),
    ],
)
def test_a_sign_error_is_reported_where_it_goes_wrong(spec, edit, stage, child, kind):
    analysis = walk_sequence(_edited(spec.skills["Frontal"], **edit), name="Frontal")
    assert analysis.outcome == "deadlock"
    assert analysis.goes_wrong_at == stage
    first = analysis.problems[0]
    assert (first.stage, first.child, first.kind) == (stage, child, kind)
    assert "+1.5" in first.message or "+4" in first.message


def _two(W_i, W_g, **kwargs):
    return ActivationDynamicsParams(children=["A", "B"], W_i=W_i, W_g=W_g, tau=[0.1], **kwargs)


def test_a_cycle_is_reported():
    # B waits hard for A's goal (-3.5: below the lower fold once the goal is lost) and switches
    # A off; with A off its goal is lost, B falls off, A comes back: for ever.
    params = _two([[3.6, -4.0], [0.0, 3.6]], [[0.0, 0.0], [-3.5, 0.0]])
    analysis = walk_sequence(params, name="AB")
    assert analysis.outcome == "cycle"
    assert analysis.cycle == (1, 3)
    assert [s.on for s in analysis.stages] == [("A",), ("B",), ("A",)]
    # With latched goals B stays on: no cycle.
    assert walk_sequence(params, goal_memory="latched").outcome == "complete"


def test_a_symmetric_competition_is_a_tie():
    analysis = walk_sequence(_two([[3.6, -4.0], [-4.0, 3.6]], [[0.0, 0.0], [0.0, 0.0]]))
    assert analysis.outcome == "tie"
    assert analysis.problems[-1].kind == "tie" and analysis.problems[-1].stage == 0


def test_competition_winners_and_margins(spec):
    box = spec.skills["Grasp-Box"]
    analysis = analyse_competition(box, name="Grasp-Box", levels=(0.0, 0.5, 1.0))
    assert len(analysis.points) == 27
    by_r = {tuple(q.responsibility): q for q in analysis.points}
    assert by_r[(1.0, 0.0, 0.0)].winner == "Frontal"
    assert by_r[(0.0, 1.0, 0.5)].winner == "Top"
    assert by_r[(0.5, 0.0, 1.0)].winner == "Slide-and-Grasp"
    assert box.w_r == 4.0
    # No child is responsible enough to come on: s = 2 - 4 (1 - r) < s_upper for r <= 0.5.
    for r in [(0.0, 0.0, 0.0), (0.5, 0.5, 0.5)]:
        assert by_r[r].outcome == "none"  # s = 2 - 4 = -2 and 2 - 2 = 0
    for r in [(1.0, 1.0, 0.0), (1.0, 1.0, 1.0)]:
        assert by_r[r].outcome == "tie"
    # The winner at r = (1, 0, 0): Frontal's stimulus is w_e = 2 less the others' outputs;
    # the losers' w_e - w_r - 4 f(Frontal).
    q = by_r[(1.0, 0.0, 0.0)]
    f = q.activation
    np.testing.assert_allclose(q.stimulus, [2.0 - 4 * (f[1] + f[2]),
                                            2.0 - 4.0 - 4 * (f[0] + f[2]),
                                            2.0 - 4.0 - 4 * (f[0] + f[1])], atol=1e-9)
    assert q.margins["Frontal"] == pytest.approx(q.stimulus[0] - S_LOWER, abs=1e-4)
    assert q.margins["Top"] == pytest.approx(S_UPPER - q.stimulus[1], abs=1e-4)
    assert analysis.smallest_margin > 2.0


def test_cli_json_holds_the_issue_fields(tmp_path, capsys):
    out = tmp_path / "frontal.json"
    assert main(["analyse", "skill", str(SPEC), "--skill", "Frontal", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["skill"] == "Frontal" and data["deadlock"] is False
    assert data["smallest_margin"] == pytest.approx(S_UPPER - 0.5, abs=1e-3)
    assert [s["on"] for s in data["stages"]][:4] == [
        ["Pre-Grasp", "Fingers-Open"], ["Grasp", "Fingers-Open"], ["Grasp", "Fingers-Close"],
        ["Fingers-Close", "Lift"],
    ]
    for stage in data["stages"]:
        assert set(stage) >= {"on", "off", "fixed_point", "margins"}
        assert set(stage["margins"]) == set(data["children"])
        assert stage["fixed_point"]["stable"] is True
    ons = [e["child"] for e in data["predicted_order"] if e["event"] == "on"]
    assert sorted(ons[:2]) == ["Fingers-Open", "Pre-Grasp"]
    assert ons[2:] == ["Grasp", "Fingers-Close", "Lift"]
    assert all(set(e) >= {"child", "event"} and e["event"] in ("on", "off")
               for e in data["predicted_order"])
    printed = capsys.readouterr().out
    assert "smallest margin: 0.534 (Lift, stage 2)" in printed


def test_cli_whole_spec_reports_every_skill_and_plots(tmp_path, capsys):
    out, plot = tmp_path / "all.json", tmp_path / "stages.png"
    assert main(["analyse", "skill", str(SPEC), "--grid", "2", "--json", str(out),
                 "--plot", str(plot)]) == 0
    data = json.loads(out.read_text())
    assert [s["skill"] for s in data["skills"]] == ["Grasp-Box", "Frontal", "Top",
                                                   "Slide-and-Grasp"]
    assert data["deadlock"] is False and data["smallest_margin"] > 0
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "smallest margin per sequence skill: Frontal 0.534, Top 0.534, Slide-and-Grasp " \
           "0.534" in printed


def test_cli_reports_a_deadlock_with_exit_1(tmp_path, capsys):
    text = SPEC.read_text()
    row = "[-0.8, 0.0, -0.8, 0.0, 0.0],"  # Grasp's row of Frontal's W_g
    assert text.count(row) == 1
    edited = tmp_path / "no_grasp_wait.yaml"
    edited.write_text(text.replace(row, "[0.0, 0.0, 0.0, 0.0, 0.0],"))
    out = tmp_path / "out.json"
    assert main(["analyse", "skill", str(edited), "--skill", "Frontal", "--json",
                 str(out)]) == 1
    data = json.loads(out.read_text())
    assert data["deadlock"] is True and data["goes_wrong_at"] == 0
    assert data["never_on"] == ["Pre-Grasp"]
    printed = capsys.readouterr().out
    assert "DEADLOCK" in printed and "goes wrong at stage 0" in printed


@pytest.mark.parametrize(
    "args, message",
    [
        (["{spec}", "--skill", "Frontl"], "--skill Frontl: not a skill of"),
        (["{tmp}/missing.yaml"], "SPEC {tmp}/missing.yaml: expected a skill spec file in "),
        (["{spec}", "--grid", "1"], "--grid: expected at least 2 levels, got 1"),
        (["{spec}", "--plot", "{tmp}/stages.jpg"], "expected a file name ending in .png"),
        (["{spec}", "--goals", "sticky"], "argument --goals: invalid choice: 'sticky'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    args = [a.format(spec=SPEC, tmp=tmp_path) for a in args]
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "analyse", "skill", *args,
         "--json", str(tmp_path / "ok.json")],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert message.format(tmp=tmp_path) in lines[0]
    assert result.stdout == ""
    assert not (tmp_path / "ok.json").exists()


def test_order_disagreements_of_simulated_events(walks):
    frontal = walks["Frontal"]

    def events(**first_on):
        return {c: {"on": [t], "off": []} for c, t in first_on.items()}

    # One stage in either order, a run that ended before Lift: no disagreement.
    assert order_disagreements(frontal, events(**{"Fingers-Open": 0.6, "Pre-Grasp": 0.55,
                                                  "Grasp": 1.4, "Fingers-Close": 2.0})) == []
    (line,) = order_disagreements(frontal, events(**{"Pre-Grasp": 0.6, "Grasp": 1.4,
                                                     "Fingers-Close": 1.2}))
    assert line == ("Fingers-Close (stage 2) came on at 1.20 s, before Grasp (stage 1) at "
                    "1.40 s")


@pytest.mark.slow
def test_predicted_order_agrees_with_the_simulated_undisturbed_grasp(tmp_path, walks):
    out = tmp_path / "undisturbed"
    subprocess.run(
        # The activation dynamics' own order; the predictor (its cost stays 0 here,
        # tests/test_simulate_grasp.py) is left out to keep the suite short.
        [sys.executable, "-m", "drake_hds.cli", "simulate",
         "undisturbed", "--out", str(out), "--no-progress", "--set", "predictor.enabled=false"],
        check=True, capture_output=True, text=True, cwd=REPO,
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["skill"] == "Frontal"
    events = summary["events"]
    frontal = walks["Frontal"]
    stage_of = frontal.first_on_stage
    first_on = {c: events[c]["on"][0] for c in frontal.children}
    # In the order the simulation switches them on, the predicted stages never go back;
    # children of one stage may come on in either order.
    by_time = sorted(frontal.children, key=first_on.get)
    assert [stage_of[c] for c in by_time] == sorted(stage_of[c] for c in by_time), first_on
    assert order_disagreements(frontal, events) == []
    # Pre-Grasp is off once Grasp is on, as predicted in stage 1.
    assert any(t > first_on["Grasp"] for t in events["Pre-Grasp"]["off"])
    assert _grouped_first_on(frontal) == [sorted(g) for g in DOCUMENTED_ORDER["Frontal"]]
