"""``drake-hds compile``: a sequence skill's W_i and W_g from precedence relations.

A precedence file (schema :class:`PrecedenceSpec`, e.g. ``diagrams/precedence/frontal.yaml``)
names a skill, its children in neuron order and relations between them, one sentence each.
Each relation sets weights with the magnitudes of the paper's Section IV (Table I) and is
realised when the stage walk of the result (:func:`~drake_hds.skills.analysis.walk_sequence`)
does what it says:

- ``X starts when A reaches its goal``: ``W_g[X][A] = -1.5``. Realised when X first comes on
  at a stage at which A's goal is reached.
- ``X starts when A and B reach their goals`` (or ``A, B and C ...``): ``W_g[X][A] =
  W_g[X][B] = -0.8``. Realised when X first comes on at a stage at which all are reached.
- ``X stops when Y starts``: ``W_i[X][Y] = -4``. Realised when X is off at every stage at which
  Y is on.
- ``X waits while Y runs``: ``W_i[X][Y] = -4``, the same weight and check, worded for an X that
  comes after Y.
- ``X and Y run together``: no weight. Realised when some stage has both on.

Rows are the neurons that receive. Keywords may be in any case; names are the children's, as
written.

Table I has both goal magnitudes: Close waits for Grasp and Lift for Close with -1.5, Grasp for
Pre-Grasp and Open with -0.8 each. With -0.8 the wait is the sum of the goal distances, a soft
"and": once all but one of the goals are reached, ``w_e - 0.8 = 1.2`` clears the fold and X
starts; the walk reveals when that happens before the last goal is reached, and the relation is
refused. Every other entry of W_i and W_g is 0, and the diagonal of W_i is w0.

"X and Y run together" adds no weight: it contradicts a relation by which one of them inhibits
the other, and needs a stage at which both are on.

:func:`compile_precedence` refuses, naming the relation, when the relations contradict each
other, when goal waits form a cycle (every child of it waits for another's goal: none can
start), when the walk is not complete (a deadlock, a tie, a cycle), when a relation is not
realised, or when a neuron's margin at some stage is below the required margin (default 0.2
stimulus units).
"""

# No `from __future__ import annotations`: yaml_load_typed reads PrecedenceSpec's field types.
import math
import re
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_hds._yaml import load_typed
from drake_hds.errors import InputError
from drake_hds.neural import ActivationDynamicsParams
from drake_hds.skills.analysis import GOAL_MEMORIES, SequenceAnalysis, walk_sequence

#: Recurrent inhibition of Section IV ("X stops when Y starts", "X waits while Y runs").
INHIBITION = -4.0
#: Goal coupling of Table I when a child waits for one goal.
GOAL_WAIT_ONE = -1.5
#: Goal coupling of Table I, per goal, when a child waits for several.
GOAL_WAIT_EACH = -0.8

#: The relation kinds, with the sentence that writes each.
RELATION_FORMS = {
    "starts_when_goals": "X starts when A reaches its goal / X starts when A and B reach their "
                         "goals",
    "stops_when_starts": "X stops when Y starts",
    "waits_while_runs": "X waits while Y runs",
    "run_together": "X and Y run together",
}

_NAME = r"[A-Za-z][A-Za-z0-9_\-]*"
_PATTERNS = {
    "starts_when_goals": re.compile(
        rf"^(?P<x>{_NAME}) starts when (?P<goals>{_NAME}(?:(?:, | and ){_NAME})*) "
        r"(?:reaches its goal|reach their goals)$"
    ),
    "stops_when_starts": re.compile(rf"^(?P<x>{_NAME}) stops when (?P<y>{_NAME}) starts$"),
    "waits_while_runs": re.compile(rf"^(?P<x>{_NAME}) waits while (?P<y>{_NAME}) runs$"),
    "run_together": re.compile(rf"^(?P<x>{_NAME}) and (?P<y>{_NAME}) run together$"),
}


#: The neuron parameters a precedence file may set, as :class:`ActivationDynamicsParams`
#: has them (the one type of the activation dynamics, the compile and the analyses): written
#: to the fragment as they are, their defaults are that type's.
NEURON_FIELDS = ("tau", "h", "w0", "beta", "kappa", "w_e", "w_r", "w_p", "w_c")

_NEURON_DEFAULTS = ActivationDynamicsParams()


@dataclass
class PrecedenceSpec:
    """A precedence file: one sequence skill described by relations between its children.

    Attributes:
        skill: the skill's name (the key of the written fragment).
        children: its children, in neuron order (the rows and columns of W_i and W_g).
        relations: one sentence each (see the module docstring).
        margin: the smallest margin, in stimulus units, that every neuron must keep at every
            stage of the walk.
        goals: the walk's goal memory, ``"active"`` or ``"latched"``
            (see :mod:`drake_hds.skills.analysis`).
        tau, h, w0, beta, kappa, w_e, w_r, w_p, w_c: the activation dynamics' other
            parameters (:data:`NEURON_FIELDS`), written to the fragment; the defaults are
            those of :class:`~drake_hds.neural.ActivationDynamicsParams` (the sequence skills
            of ``diagrams/grasp_box.yaml`` and ``diagrams/precedence/frontal.yaml`` set
            ``tau: [0.15]``).
    """

    skill: str = ""
    children: list[str] = field(default_factory=list)
    relations: list[str] = field(default_factory=list)
    margin: float = 0.2
    goals: str = "active"
    tau: list[float] = field(default_factory=lambda: list(_NEURON_DEFAULTS.tau))
    h: float = _NEURON_DEFAULTS.h
    w0: float = _NEURON_DEFAULTS.w0
    beta: float = _NEURON_DEFAULTS.beta
    kappa: float = _NEURON_DEFAULTS.kappa
    w_e: float = _NEURON_DEFAULTS.w_e
    w_r: float = _NEURON_DEFAULTS.w_r
    w_p: float = _NEURON_DEFAULTS.w_p
    w_c: float = _NEURON_DEFAULTS.w_c


@dataclass(frozen=True)
class Relation:
    """One parsed relation.

    Attributes:
        index: its position in the file's ``relations``.
        text: the sentence as written.
        kind: a key of :data:`RELATION_FORMS`.
        subject: X.
        others: the goals X waits for, or Y.
    """

    index: int
    text: str
    kind: str
    subject: str
    others: tuple[str, ...]

    @property
    def label(self) -> str:
        return f"relations[{self.index}] '{self.text}'"


@dataclass(frozen=True)
class Refusal:
    """Why the relations cannot be compiled: the relations at fault and the reason."""

    relations: tuple[Relation, ...]
    reason: str

    @property
    def message(self) -> str:
        names = " and ".join(r.label for r in self.relations) or "the relations"
        return f"{names}: {self.reason}"


@dataclass(frozen=True)
class CompiledSkill:
    """The result of :func:`compile_precedence`.

    Attributes:
        spec: the precedence file.
        relations: its parsed relations.
        params: the skill's activation dynamics with the compiled W_i and W_g.
        analysis: the stage walk of ``params`` (None when a contradiction or a cycle of goal
            waits is refused before any walk).
        margin: the margin required.
        refusals: empty when the skill is certified.
    """

    spec: PrecedenceSpec
    relations: tuple[Relation, ...]
    params: ActivationDynamicsParams
    analysis: SequenceAnalysis | None
    margin: float
    refusals: tuple[Refusal, ...]

    @property
    def ok(self) -> bool:
        return not self.refusals


def parse_relation(text: str, index: int, children: list[str]) -> Relation:
    """Parses one relation sentence (keywords in any case, names as written).

    Raises:
        ValueError: naming what was expected, for a sentence of no known form, a name that
            is not a child, or a relation of a child with itself.
    """
    if not isinstance(text, str):
        raise ValueError(f"expected a sentence, got {text!r}")
    sentence = " ".join(text.split()).rstrip(".")
    for kind, pattern in _PATTERNS.items():
        match = re.match(pattern.pattern, sentence, flags=re.IGNORECASE)
        if match is None:
            continue
        subject = match["x"]
        if kind == "starts_when_goals":
            others = tuple(re.split(r", | and ", match["goals"], flags=re.IGNORECASE))
        else:
            others = (match["y"],)
        for name in (subject, *others):
            if name not in children:
                raise ValueError(f"{text!r}: {name!r} is not a child (expected one of "
                                 f"{children})")
        if subject in others:
            raise ValueError(f"{text!r}: a relation of {subject} with itself")
        if len(set(others)) != len(others):
            raise ValueError(f"{text!r}: a goal is named twice")
        return Relation(index=index, text=text, kind=kind, subject=subject, others=others)
    forms = "; ".join(f"'{f}'" for f in RELATION_FORMS.values())
    raise ValueError(f"{text!r}: expected one of the forms {forms}")


def _check_name(where: str, key: str, name) -> None:
    if not isinstance(name, str) or not re.fullmatch(_NAME, name):
        raise InputError(f"{where}: {key}: expected a name of letters, digits, '-' and '_' "
                         f"that starts with a letter, got {name!r}")


def load_precedence(path: str | Path) -> tuple[PrecedenceSpec, list[Relation]]:
    """Loads a precedence file and parses its relations.

    Raises:
        InputError: one line naming the file, the key and what was expected (unknown keys,
            wrong types, a malformed relation, an unknown child, a second "starts when" for
            one child, a repeated relation, invalid activation-dynamics parameters).
    """
    where = str(path)
    spec = load_typed(PrecedenceSpec, filename=path)
    _check_name(where, "skill", spec.skill)
    if not spec.children:
        raise InputError(f"{where}: children: expected at least one child")
    for k, child in enumerate(spec.children):
        _check_name(where, f"children[{k}]", child)
    if len(set(spec.children)) != len(spec.children):
        dup = sorted({c for c in spec.children if spec.children.count(c) > 1})
        raise InputError(f"{where}: children: expected unique names, {dup} repeat")
    if not spec.relations:
        raise InputError(f"{where}: relations: expected at least one relation")
    if not (math.isfinite(spec.margin) and spec.margin >= 0):
        raise InputError(f"{where}: margin: expected a number >= 0, got {spec.margin}")
    if spec.goals not in GOAL_MEMORIES:
        raise InputError(f"{where}: goals: expected one of {list(GOAL_MEMORIES)}, got "
                         f"{spec.goals!r}")
    try:
        skill_params(spec, [], check=True)
    except ValueError as e:
        message = str(e).replace("ActivationDynamicsParams.", "")
        raise InputError(f"{where}: {message}") from None
    relations: list[Relation] = []
    for k, text in enumerate(spec.relations):
        try:
            relation = parse_relation(text, k, spec.children)
        except ValueError as e:
            raise InputError(f"{where}: relations[{k}]: {e}") from None
        for other in relations:
            if (other.kind, other.subject, set(other.others)) == (
                relation.kind, relation.subject, set(relation.others)
            ) or (relation.kind == other.kind == "run_together"
                  and {relation.subject, *relation.others} == {other.subject, *other.others}):
                raise InputError(f"{where}: relations[{k}]: repeats relations[{other.index}]")
            if relation.kind == other.kind == "starts_when_goals" and (
                relation.subject == other.subject
            ):
                raise InputError(
                    f"{where}: relations[{k}]: a second 'starts when' for {relation.subject} "
                    f"(relations[{other.index}]); write one, e.g. '{relation.subject} starts "
                    f"when A and B reach their goals'"
                )
        relations.append(relation)
    return spec, relations


def compile_weights(children: list[str], relations: list[Relation]) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """(W_i off-diagonal, W_g) of the relations (see the module docstring); the diagonal of
    the returned W_i is 0, :func:`skill_params` puts w0 there."""
    n = len(children)
    index = {c: i for i, c in enumerate(children)}
    W_i = np.zeros((n, n))
    W_g = np.zeros((n, n))
    for r in relations:
        i = index[r.subject]
        if r.kind == "starts_when_goals":
            w = GOAL_WAIT_ONE if len(r.others) == 1 else GOAL_WAIT_EACH
            for goal in r.others:
                W_g[i, index[goal]] = w
        elif r.kind in ("stops_when_starts", "waits_while_runs"):
            W_i[i, index[r.others[0]]] = INHIBITION
    return W_i, W_g


def skill_params(spec: PrecedenceSpec, relations: list[Relation], *,
                 check: bool = False) -> ActivationDynamicsParams:
    """The skill's activation dynamics: the compiled weights and the file's other parameters.

    Raises:
        ValueError: (with ``check``) from :meth:`ActivationDynamicsParams.validated`.
    """
    W_i, W_g = compile_weights(spec.children, relations)
    W_i = W_i + np.eye(len(spec.children)) * spec.w0
    neurons = {name: getattr(spec, name) for name in NEURON_FIELDS}
    params = ActivationDynamicsParams(
        children=list(spec.children),
        W_i=[[float(w) for w in row] for row in W_i],
        W_g=[[float(w) for w in row] for row in W_g],
        **{**neurons, "tau": list(spec.tau)}, aggregation="sequence",
    )
    if check:
        params.validated()
    return params


def _static_refusals(relations: list[Relation]) -> list[Refusal]:
    """Contradictions and cycles of goal waits, found from the relations alone."""
    refusals = []
    inhibits = {(r.subject, r.others[0]): r for r in relations
                if r.kind in ("stops_when_starts", "waits_while_runs")}
    for r in relations:
        if r.kind != "run_together":
            continue
        a, b = r.subject, r.others[0]
        for pair in ((a, b), (b, a)):
            if pair in inhibits:
                refusals.append(Refusal(
                    (r, inhibits[pair]),
                    f"contradict each other: {pair[1]} inhibits {pair[0]} (W_i -4), so they "
                    f"cannot run together",
                ))
    waits = {r.subject: r for r in relations if r.kind == "starts_when_goals"}
    state: dict[str, int] = {}

    def visit(name: str, path: list[str]) -> list[str] | None:
        state[name] = 1
        path.append(name)
        for goal in waits[name].others if name in waits else ():
            if state.get(goal) == 1:
                return path[path.index(goal):]
            if goal not in state:
                found = visit(goal, path)
                if found:
                    return found
        path.pop()
        state[name] = 2
        return None

    for name in waits:
        if name in state:
            continue
        cycle = visit(name, [])
        if cycle:
            steps = ", ".join(
                f"{a} waits for the goal of {b}"
                for a, b in zip(cycle, cycle[1:] + cycle[:1], strict=True)
            )
            refusals.append(Refusal(
                tuple(waits[c] for c in cycle),
                f"form a cycle ({' -> '.join(cycle + cycle[:1])}): {steps}; none of them can "
                f"start",
            ))
    return refusals


def _relation_refusals(relations: list[Relation], analysis: SequenceAnalysis) -> list[Refusal]:
    """The relations that the walk does not realise."""
    stages = analysis.stages
    first_on = analysis.first_on_stage
    index = {c: i for i, c in enumerate(analysis.children)}
    refusals = []
    for r in relations:
        x = r.subject
        if r.kind == "starts_when_goals":
            if x not in first_on:
                continue  # reported with the walk's outcome
            stage = stages[first_on[x]]
            missing = [a for a in r.others if stage.goal_distance[index[a]] != 0]
            if missing:
                refusals.append(Refusal(
                    (r,), f"{x} comes on at stage {stage.index} while the goal of "
                    f"{', '.join(missing)} is not reached",
                ))
        elif r.kind in ("stops_when_starts", "waits_while_runs"):
            y = r.others[0]
            both = [s.index for s in stages if x in s.on and y in s.on]
            if both:
                refusals.append(Refusal(
                    (r,), f"{x} and {y} are both on at stage {both[0]}",
                ))
        else:
            y = r.others[0]
            if not any(x in s.on and y in s.on for s in stages):
                refusals.append(Refusal((r,), f"{x} and {y} are never on at the same stage"))
    return refusals


def _blame(relations: list[Relation], analysis: SequenceAnalysis, child: str,
           stage_index: int) -> tuple[Relation, ...]:
    """The relations that decide ``child``'s state at a stage: for a child off, its
    "starts when" with a goal not reached and the inhibitions by children on; for a child
    on, the inhibitions by children that are partly active."""
    stage = analysis.stages[stage_index]
    names = analysis.children
    index = {c: i for i, c in enumerate(names)}
    on = child in stage.on
    found = []
    for r in relations:
        if r.subject != child:
            continue
        if r.kind == "starts_when_goals" and not on and any(
            stage.goal_distance[index[a]] != 0 for a in r.others
        ):
            found.append(r)
        elif r.kind in ("stops_when_starts", "waits_while_runs"):
            a = stage.activation[index[r.others[0]]]
            if (not on and a > 0.5) or (on and a > 0.05):
                found.append(r)
    return tuple(found)


def _culprits(relations: list[Relation], problem) -> tuple[Relation, ...]:
    """The relations behind a problem of the walk."""
    child, involved = problem.child, set(problem.involved)
    if problem.kind == "held_off":
        return tuple(r for r in relations if r.subject == child
                     and r.kind in ("stops_when_starts", "waits_while_runs")
                     and r.others[0] in involved)
    if problem.kind == "waiting":
        return tuple(r for r in relations
                     if r.subject == child and r.kind == "starts_when_goals")
    if problem.kind == "tie":
        rivals = {child} | involved
        return tuple(r for r in relations if r.subject in rivals
                     and (r.kind != "run_together" or r.others[0] in rivals))
    return ()


def _walk_refusals(relations: list[Relation], analysis: SequenceAnalysis,
                   margin: float) -> list[Refusal]:
    refusals = []
    if analysis.outcome != "complete":
        for problem in analysis.problems:
            if problem.kind in ("held_off", "waiting", "tie", "cycle"):
                refusals.append(Refusal(_culprits(relations, problem),
                                        f"{analysis.outcome}: {problem.message}"))
    for stage in analysis.stages:
        for child, m in stage.margins.items():
            if m >= margin:
                continue
            state = "on" if child in stage.on else "off"
            refusals.append(Refusal(
                _blame(relations, analysis, child, stage.index),
                f"at stage {stage.index}, {child} is {state} with a margin of {m:.3f} "
                f"stimulus units, below the required {margin:g}",
            ))
    return refusals


def compile_precedence(spec: PrecedenceSpec, relations: list[Relation], *,
                       margin: float | None = None) -> CompiledSkill:
    """Compiles and certifies the relations (see the module docstring).

    Args:
        spec, relations: from :func:`load_precedence`.
        margin: the required margin; by default the file's.
    """
    margin = spec.margin if margin is None else float(margin)
    params = skill_params(spec, relations)
    refusals = _static_refusals(relations)
    if refusals:
        return CompiledSkill(spec, tuple(relations), params, None, margin, tuple(refusals))
    analysis = walk_sequence(params, name=spec.skill, goal_memory=spec.goals)
    refusals = _walk_refusals(relations, analysis, margin)
    refusals += _relation_refusals(relations, analysis)
    return CompiledSkill(spec, tuple(relations), params, analysis, margin, tuple(refusals))


def _matrix_yaml(key: str, M) -> list[str]:
    indent = " " * (len(key) + 7)
    rows = [", ".join(repr(float(w)) for w in row) for row in M]
    lines = [f"    {key}: [[{rows[0]}]" + ("," if len(rows) > 1 else "]")]
    for k, row in enumerate(rows[1:], start=1):
        lines.append(f"{indent}[{row}]" + ("," if k < len(rows) - 1 else "]"))
    return lines


def format_fragment(compiled: CompiledSkill, *, source: str = "") -> str:
    """The spec fragment: ``skills: {<skill>: {children, W_i, W_g, ...}}`` with a header that
    lists the relations and the certificate."""
    p, a = compiled.params, compiled.analysis
    lines = textwrap.wrap(
        f"The activation dynamics of {compiled.spec.skill}, written by `drake-hds compile"
        f"{' ' + source if source else ''}` from:", width=96, initial_indent="# ",
        subsequent_indent="# ",
    )
    lines += [f"#   {r.text}" for r in compiled.relations]
    lines += [
        "# Rows and columns follow `children`; row i is the neuron that receives; the diagonal",
        "# of W_i is w0. Weights of the paper's Section IV: -4 inhibition, -1.5 for one goal,",
        "# -0.8 each for several.",
    ]
    if a is not None:
        order = " | ".join(", ".join(f"{e.child} {e.event}" for e in s.events)
                           for s in a.stages if s.events)
        stage, child, margin = a.smallest_margin
        lines += textwrap.wrap(
            f"Stage walk (goals {a.goal_memory}): {order}. Smallest margin {margin:.3f} "
            f"({child}, stage {stage}); required {compiled.margin:g}.",
            width=96, initial_indent="# ", subsequent_indent="# ",
        )
    lines += [
        "# Merge it into the `skills:` of a skill spec.",
        "skills:",
        f"  {compiled.spec.skill}:",
        f"    children: [{', '.join(p.children)}]",
        *_matrix_yaml("W_i", p.W_i),
        *_matrix_yaml("W_g", p.W_g),
        f"    tau: [{', '.join(repr(float(t)) for t in p.tau)}]",
    ]
    for name in NEURON_FIELDS[1:]:
        lines.append(f"    {name}: {float(getattr(p, name))!r}")
    lines.append("    aggregation: sequence")
    return "\n".join(lines) + "\n"


__all__ = [
    "CompiledSkill",
    "GOAL_WAIT_EACH",
    "GOAL_WAIT_ONE",
    "INHIBITION",
    "NEURON_FIELDS",
    "PrecedenceSpec",
    "RELATION_FORMS",
    "Refusal",
    "Relation",
    "compile_precedence",
    "compile_weights",
    "format_fragment",
    "load_precedence",
    "parse_relation",
    "skill_params",
]
