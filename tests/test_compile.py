"""`drake-hds compile`: W_i and W_g from precedence relations, certified by the stage walk.

Table I is the expected answer for diagrams/precedence/frontal.yaml (written out in
paper_table_i.py, not derived from the compiler); the stage order of the result is compared
with the walk of the hand-written Frontal of diagrams/grasp_box.yaml.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from paper_table_i import TABLE_I_W_G, TABLE_I_W_I

from drake_hds._yaml import load_typed
from drake_hds.cli import main
from drake_hds.errors import InputError
from drake_hds.skills import SkillSpec, load_skill_spec
from drake_hds.skills.analysis import walk_sequence
from drake_hds.skills.compile import compile_precedence, load_precedence

REPO = Path(__file__).resolve().parents[1]
FRONTAL = REPO / "diagrams" / "precedence" / "frontal.yaml"
SPEC = REPO / "diagrams" / "grasp_box.yaml"


def _write(tmp_path, text, name="precedence.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_table_i_from_its_relations(tmp_path, capsys):
    out = tmp_path / "frontal_fragment.yaml"
    assert main(["compile", str(FRONTAL), "--out", str(out)]) == 0
    assert "certified" in capsys.readouterr().out
    fragment = load_typed(SkillSpec, filename=out)
    frontal = fragment.skills["Frontal"]
    assert frontal.children == ["Pre-Grasp", "Grasp", "Fingers-Open", "Fingers-Close", "Lift"]
    # The sign pattern of Table I, and its magnitudes.
    np.testing.assert_array_equal(np.sign(frontal.W_i), np.sign(TABLE_I_W_I))
    np.testing.assert_array_equal(np.sign(frontal.W_g), np.sign(TABLE_I_W_G))
    np.testing.assert_allclose(frontal.W_i, TABLE_I_W_I, atol=0)
    np.testing.assert_allclose(frontal.W_g, TABLE_I_W_G, atol=0)
    assert (frontal.w_e, frontal.w_r, frontal.w_p, frontal.w_c) == (2.0, 4.0, 4.0, 0.0)
    # Its analysis gives the stage order of the hand-written Frontal.
    written = walk_sequence(load_skill_spec(SPEC).skills["Frontal"])
    compiled = walk_sequence(frontal)
    assert [s.on for s in compiled.stages] == [s.on for s in written.stages]
    assert [(e.child, e.event) for e in compiled.predicted_order] == [
        (e.child, e.event) for e in written.predicted_order
    ]


def test_every_relation_is_checked_on_the_walk():
    spec, relations = load_precedence(FRONTAL)
    compiled = compile_precedence(spec, relations)
    assert compiled.ok and compiled.analysis.outcome == "complete"
    assert compiled.margin == 0.2
    assert compiled.analysis.smallest_margin[2] >= 0.2


def test_a_cycle_of_goal_waits_is_refused_naming_it(tmp_path):
    path = _write(tmp_path, "skill: AB\nchildren: [A, B]\nrelations:\n"
                  "  - A starts when B reaches its goal\n"
                  "  - B starts when A reaches its goal\n")
    out = tmp_path / "out.yaml"
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "compile", str(path), "--out", str(out)],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 1
    assert "refused: relations[0] 'A starts when B reaches its goal' and relations[1] 'B " \
           "starts when A reaches its goal': form a cycle (A -> B -> A)" in result.stderr
    assert not out.exists()


def test_a_margin_below_the_required_one_is_refused_naming_the_relation(tmp_path, capsys):
    out = tmp_path / "out.yaml"
    # Table I's one-goal waits hold Close and Lift s_upper - 0.5 = 0.53 below their fold.
    assert main(["compile", str(FRONTAL), "--out", str(out), "--margin", "0.6"]) == 1
    err = capsys.readouterr().err
    assert ("refused: relations[1] 'Fingers-Close starts when Grasp reaches its goal': at "
            "stage 1, Fingers-Close is off with a margin of 0.534") in err
    assert "relations[2] 'Lift starts when Fingers-Close reaches its goal'" in err
    assert not out.exists()


def test_a_soft_and_that_starts_early_is_refused(tmp_path):
    # With -0.8 per goal, C starts once A's goal is reached, before B's.
    path = _write(tmp_path, "skill: ABC\nchildren: [A, B, C]\nrelations:\n"
                  "  - B starts when A reaches its goal\n"
                  "  - A stops when B starts\n"
                  "  - C starts when A and B reach their goals\n")
    compiled = compile_precedence(*load_precedence(path))
    assert not compiled.ok
    messages = [r.message for r in compiled.refusals]
    assert ("relations[2] 'C starts when A and B reach their goals': C comes on at stage 1 "
            "while the goal of B is not reached") in messages


def test_contradicting_relations_are_refused(tmp_path):
    path = _write(tmp_path, "skill: AB\nchildren: [A, B]\nrelations:\n"
                  "  - A and B run together\n"
                  "  - A stops when B starts\n")
    compiled = compile_precedence(*load_precedence(path))
    (refusal,) = compiled.refusals
    assert [r.index for r in refusal.relations] == [0, 1]
    assert "contradict each other" in refusal.message
    assert compiled.analysis is None


def test_mutual_waits_are_a_tie_naming_both_relations(tmp_path):
    path = _write(tmp_path, "skill: AB\nchildren: [A, B]\nrelations:\n"
                  "  - A waits while B runs\n"
                  "  - B waits while A runs\n")
    compiled = compile_precedence(*load_precedence(path))
    assert compiled.analysis.outcome == "tie"
    tie = next(r for r in compiled.refusals if r.reason.startswith("tie"))
    assert {r.index for r in tie.relations} == {0, 1}


@pytest.mark.parametrize(
    "text, message",
    [
        ("skill: AB\nchildren: [A, B]\nrelations: [A begins after B]\n",
         "relations[0]: 'A begins after B': expected one of the forms"),
        ("skill: AB\nchildren: [A, B]\nrelations: [A stops when C starts]\n",
         "relations[0]: 'A stops when C starts': 'C' is not a child"),
        ("skill: AB\nchildren: [A, B]\nrelations: [A stops when A starts]\n",
         "a relation of A with itself"),
        ("skill: AB\nchildren: [A, B]\nrelations:\n  - B starts when A reaches its goal\n"
         "  - B starts when A reaches its goal\n", "relations[1]: repeats relations[0]"),
        ("skill: ABC\nchildren: [A, B, C]\nrelations:\n  - C starts when A reaches its goal\n"
         "  - C starts when B reaches its goal\n",
         "relations[1]: a second 'starts when' for C (relations[0])"),
        ("skill: AB\nchildren: [A, B]\nrelation: [A stops when B starts]\n",
         "relation: unknown key"),
        ("skill: AB\nchildren: [A, A]\nrelations: [A stops when B starts]\n",
         "children: expected unique names"),
        ("skill: AB\nchildren: [A, B]\nrelations: []\n", "relations: expected at least one"),
        ("skill: AB\nchildren: [A, B]\nrelations: [A stops when B starts]\nmargin: -1\n",
         "margin: expected a number >= 0"),
        ("skill: AB\nchildren: [A, B]\nrelations: [A stops when B starts]\ntau: [0.1, -1]\n",
         "tau: expected finite values > 0 s"),
        ("skill: AB\nchildren: [A, B]\nrelations: [A stops when B starts\n", "not valid YAML"),
    ],
)
def test_malformed_precedence_is_one_line_and_exit_2(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(InputError, match=None) as error:
        load_precedence(path)
    assert message in str(error.value) and str(path) in str(error.value)
    out = tmp_path / "out.yaml"
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "compile", str(path), "--out", str(out)],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert result.stdout == "" and not out.exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["{tmp}/missing.yaml", "--out", "{tmp}/o.yaml"], "PRECEDENCE {tmp}/missing.yaml: "
         "expected a precedence file in "),
        (["{frontal}", "--out", "{tmp}/o.txt"], "--out {tmp}/o.txt: expected a file name "
         "ending in .yaml, .yml"),
        (["{frontal}", "--out", "{tmp}/o.yaml", "--margin", "-0.1"],
         "--margin: expected a number >= 0"),
        (["{frontal}"], "the following arguments are required: --out"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, args, message):
    args = [a.format(tmp=tmp_path, frontal=FRONTAL) for a in args]
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "compile", *args],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message.format(tmp=tmp_path) in lines[0], result.stderr
    assert not list(tmp_path.iterdir())
