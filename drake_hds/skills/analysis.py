"""What a skill's activation dynamics will do, predicted from the network alone (no physics).

A **sequence skill** (paper Section III-B, Table I) is walked stage by stage:

1. Stage 0 starts from the network at rest (``u = h``, ``c = 0``) with ``a_AD = 1`` and every
   child's ``g = 1``, ``r = 1``, ``p = 0`` (and ``C = 0``).
2. The network is **simulated alone** (Drake ``Simulator``, error-controlled RK3, inputs
   fixed) until it is at rest; that state is made exact by Newton and classified by the
   eigenvalues of Drake's ``Linearize`` (:func:`~drake_hds.neural.analysis.polish_fixed_point`).
   The children with output ``f(u) > 0.5`` are **on** (the threshold of the ``on``/``off``
   events of ``drake-hds simulate``).
3. The children that are on are taken to reach their goals: the next stage starts from this
   fixed point with their ``g`` set to 0.
4. The walk ends when a stage would change nothing (the same goals reached as for this one),
   when no child is on before the skill's goal is reached, when a stage repeats an earlier one
   (a cycle), or when the network comes to rest at an unstable fixed point, or breaks the
   symmetry between two children it cannot tell apart (a tie that noise decides).

``goal_memory`` says which goals count as reached. ``"active"`` (default): those of the
children on at the previous stage; a child that has switched off has ``g = 1`` again, since
its successors move the robot away from its goal (the fingers close, leaving Open's goal; the
hand descends, leaving the approach's). ``"latched"``: a goal once reached stays reached for
the rest of the walk. The two differ where a child is held back only by a predecessor's goal:
with latched goals Slide-Grasp of ``diagrams/grasp_box.yaml`` comes on again during
Slide-Lift (its only inhibitor, Slide-Push, is off by then), although on the robot the
approach's goal, 11.5 cm above the book's top, is then 8 cm above the hand that holds the book,
three times its ``goal_range``: ``g = 1``, as ``"active"`` has it. Cycles need ``"active"``:
with latched goals each stage reaches more goals than the one before, or the walk ends.

The sequence is **complete** when every child has been on at some stage; its last child has
then reached its goal, which is the skill's (``aggregation: sequence``). A walk that ends with
children that never came on is a **deadlock**: they wait for ever.

**Margins.** With the other neurons held at their outputs, neuron i is a single bistable neuron
(Eq. 3) under its stimulus ``s_i`` (Eq. 5-10, without the self-excitation). It switches on when
``s_i`` rises above the fold ``s_upper`` (its resting fixed point vanishes) and off when ``s_i``
falls below ``s_lower`` (its active one vanishes); see
:func:`~drake_hds.neural.analysis.bifurcation_stimuli`. Its margin at a stage is the distance
from its stimulus to the fold that would flip it, in stimulus units::

    margin_i = s_i - s_lower    (on)          margin_i = s_upper - s_i    (off)

A positive margin is how much unmodelled input (a goal distance that is not quite 0, a
responsibility below 1, a prediction error) the stage tolerates before neuron i flips. A
negative margin means the neuron sits on the middle branch, held there by the network.

**Diagnostics** name the stage at which something goes wrong:

- ``early_start``: a child comes on while a goal it is coupled to (``W_g[i][j] != 0``) is not
  reached: the wait is too weak, or its sign excites instead of inhibiting.
- ``excitation``: a child is on only through an excitatory coupling (positive ``W_i`` or
  ``W_g`` entry): with the inhibitory sign the paper uses, it would switch off.
- ``held_off``: in a deadlocked walk, the first stage at which a child that never comes on
  could have started by its own inputs (its goals reached), and which children hold it off.
- ``waiting``: in a deadlocked walk, a child that never comes on because it waits for goals
  that are never reached (at the last stage).
- ``tie``, ``cycle``: as above.

A **competitive skill** is analysed over a grid of its children's responsibilities: from rest,
with ``a_AD = 1``, ``g = 1`` and ``p = 0``, which child the network switches on, and the
margins of that fixed point (:func:`analyse_competition`).

The text and figures of the results are :mod:`drake_hds.skills.report`; ``compile``
(:mod:`drake_hds.skills.compile`) certifies its weights with :func:`walk_sequence`. It is
here, in :mod:`drake_hds.skills`, beside the compile that uses it, and not in
:mod:`drake_hds.neural`: it analyses a skill (its children, their goals, its aggregation),
and a neuron's own analysis (:mod:`drake_hds.neural.analysis`) is what it builds on.

Long because the sequence walk, its diagnostics and the competition grid are one analysis of
one network model (``_Network``: the activation dynamics simulated alone, its rest points and
margins); split, the parts would share that model's private helpers across modules.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from drake_hds.neural.activation_dynamics import ActivationDynamics, ActivationDynamicsParams
from drake_hds.neural.analysis import (
    NetworkFixedPoint,
    NeuronParams,
    bifurcation_stimuli,
    classify_fixed_point,
    fix_inputs,
    polish_fixed_point,
)
from drake_hds.neural.neuron import STIMULUS_TERM_NAMES, sigmoid

#: What a reached goal does when its child switches off (see the module docstring).
GOAL_MEMORIES = ("active", "latched")

#: An output above this is "on" (the threshold of the events of ``drake-hds simulate``).
ON_THRESHOLD = 0.5

#: How every fixed point is found; reported with the results.
METHOD = (
    "simulation of the activation dynamics alone (Drake Simulator, error-controlled RK3, "
    "inputs fixed) from the previous stage's fixed point until at rest, made exact by Newton "
    "and classified by the eigenvalues of Linearize"
)

#: The outcomes of a sequence walk.
OUTCOMES = ("complete", "deadlock", "cycle", "tie")


@dataclass(frozen=True)
class Event:
    """A child's output crossing :data:`ON_THRESHOLD` during a stage.

    Attributes:
        child: the child's name.
        event: ``"on"`` (upwards) or ``"off"``.
        stage: the stage in which it happens.
        t: seconds since the stage began (time of the activation dynamics alone).
    """

    child: str
    event: str
    stage: int
    t: float


@dataclass(frozen=True)
class Problem:
    """A diagnostic of the walk: what goes wrong, at which stage, for which child.

    Attributes:
        stage: the stage at which it goes wrong.
        child: the child it concerns ("" for the network as a whole).
        kind: ``early_start``, ``excitation``, ``held_off``, ``waiting``, ``tie`` or ``cycle``.
        message: one line that says so.
        involved: the other children involved: the goals waited for (``early_start``,
            ``waiting``), the excitation's source, the children that hold it off
            (``held_off``), the other children of a tie.
    """

    stage: int
    child: str
    kind: str
    message: str
    involved: tuple[str, ...] = ()


@dataclass(frozen=True)
class Stage:
    """One stage of the walk.

    Attributes:
        index: 0, 1, ...
        goal_distance: (N,) the ``g`` the stage runs with (0: the goal is reached).
        fixed_point: where the network comes to rest, with its Linearize eigenvalues.
        activation, stimulus: (N,) ``f(u)`` and ``s`` (Eq. 5-10) at the fixed point.
        terms: (6, N) the stimulus terms at the fixed point, in the order of
            :data:`~drake_hds.neural.STIMULUS_TERM_NAMES`.
        on, off: the children on and off at the fixed point, in neuron order.
        events: the crossings during the stage, in time order.
        margins: child -> margin to the fold that would flip it (see the module docstring).
        settle_time: seconds the network took to come to rest.
    """

    index: int
    goal_distance: np.ndarray
    fixed_point: NetworkFixedPoint
    activation: np.ndarray
    stimulus: np.ndarray
    terms: np.ndarray
    on: tuple[str, ...]
    off: tuple[str, ...]
    events: tuple[Event, ...]
    margins: dict[str, float]
    settle_time: float

    @property
    def smallest_margin(self) -> tuple[str, float]:
        """(child, margin) of the neuron closest to flipping."""
        child = min(self.margins, key=self.margins.get)
        return child, self.margins[child]


@dataclass(frozen=True)
class SequenceAnalysis:
    """The stage walk of a sequence skill (see the module docstring).

    Attributes:
        skill: the skill's name.
        params: its activation dynamics.
        goal_memory: ``"latched"`` or ``"active"``.
        fold_stimuli: (s_lower, s_upper) of its neurons.
        stages: the stages, in order.
        outcome: one of :data:`OUTCOMES`.
        cycle: (j, k) when stage k repeats stage j, else None.
        never_on: the children that were on at no stage's fixed point.
        problems: the diagnostics, earliest stage first.
    """

    skill: str
    params: ActivationDynamicsParams
    goal_memory: str
    fold_stimuli: tuple[float, float]
    stages: tuple[Stage, ...]
    outcome: str
    cycle: tuple[int, int] | None
    never_on: tuple[str, ...]
    problems: tuple[Problem, ...]

    @property
    def children(self) -> list[str]:
        return list(self.params.children)

    @property
    def deadlock(self) -> bool:
        return self.outcome == "deadlock"

    @property
    def ok(self) -> bool:
        """The walk runs every child and ends at rest."""
        return self.outcome == "complete"

    @property
    def predicted_order(self) -> list[Event]:
        """Every crossing of every stage, stage by stage, in time order within a stage."""
        return [e for stage in self.stages for e in stage.events]

    @property
    def first_on_stage(self) -> dict[str, int]:
        """child -> the first stage at whose fixed point it is on (children never on absent)."""
        first: dict[str, int] = {}
        for stage in self.stages:
            for child in stage.on:
                first.setdefault(child, stage.index)
        return first

    @property
    def smallest_margin(self) -> tuple[int, str, float]:
        """(stage, child, margin) of the smallest margin of the walk."""
        return min(
            ((s.index, *s.smallest_margin) for s in self.stages), key=lambda item: item[2]
        )

    @property
    def goes_wrong_at(self) -> int | None:
        """The earliest stage with a diagnostic, or None."""
        return min((p.stage for p in self.problems), default=None)

    def to_dict(self) -> dict:
        """The results as a JSON-ready dict (the file of ``drake-hds analyse skill --json``)."""
        stage, child, margin = self.smallest_margin
        p = self.params
        return {
            "skill": self.skill,
            "aggregation": p.aggregation,
            "children": self.children,
            "method": METHOD,
            "goal_memory": self.goal_memory,
            "fold_stimuli": {"s_lower": self.fold_stimuli[0], "s_upper": self.fold_stimuli[1]},
            "stages": [_stage_dict(s, self.children) for s in self.stages],
            "predicted_order": [
                {"child": e.child, "event": e.event, "stage": e.stage, "t": e.t}
                for e in self.predicted_order
            ],
            "smallest_margin": margin,
            "smallest_margin_at": {"stage": stage, "child": child},
            "outcome": self.outcome,
            "deadlock": self.deadlock,
            "cycle": None if self.cycle is None else {
                "from_stage": self.cycle[0], "to_stage": self.cycle[1]
            },
            "never_on": list(self.never_on),
            "goes_wrong_at": self.goes_wrong_at,
            "problems": [
                {"stage": q.stage, "child": q.child, "kind": q.kind, "message": q.message,
                 "involved": list(q.involved)}
                for q in self.problems
            ],
        }


def _fixed_point_dict(fp: NetworkFixedPoint, names, activation, stimulus) -> dict:
    eig = sorted(fp.eigenvalues, key=lambda z: -z.real)
    return {
        "u": dict(zip(names, map(float, fp.u), strict=True)),
        "activation": dict(zip(names, map(float, activation), strict=True)),
        "stimulus": dict(zip(names, map(float, stimulus), strict=True)),
        "stable": fp.stable,
        "max_real_eigenvalue": float(eig[0].real),
        "eigenvalues": [[float(z.real), float(z.imag)] for z in eig],
    }


def _stage_dict(stage: Stage, names: list[str]) -> dict:
    child, margin = stage.smallest_margin
    return {
        "index": stage.index,
        "goals_reached": [c for c, g in zip(names, stage.goal_distance, strict=True) if g == 0],
        "on": list(stage.on),
        "off": list(stage.off),
        "events": [{"child": e.child, "event": e.event, "t": e.t} for e in stage.events],
        "fixed_point": _fixed_point_dict(stage.fixed_point, names, stage.activation,
                                         stage.stimulus),
        "margins": dict(stage.margins),
        "smallest_margin": {"child": child, "margin": margin},
        "settle_time": stage.settle_time,
    }


def fold_stimuli(params: ActivationDynamicsParams) -> tuple[float, float]:
    """(s_lower, s_upper) of the network's neurons (they share h, w0, beta, kappa).

    Raises:
        ValueError: if the neurons are monostable (no fold, so no margin).
    """
    neuron = NeuronParams.of(params)
    folds = bifurcation_stimuli(neuron)
    if len(folds) != 2:
        raise ValueError(
            f"the neurons (h = {params.h}, w0 = {params.w0}, beta = {params.beta}, kappa = "
            f"{params.kappa}) are monostable: there is no fold, so no switching margin"
        )
    return folds[0], folds[1]


class _Network:
    """An ActivationDynamics with fixed inputs, simulated to rest and evaluated there."""

    def __init__(self, params: ActivationDynamicsParams, *, a_AD: float, r, p):
        self.system = ActivationDynamics(params)
        self.system.set_name("analysed")
        self.params = params
        self.n = self.system.num_neurons
        self.names = self.system.names
        self.a_AD = float(a_AD)
        self.r = np.broadcast_to(np.asarray(r, dtype=float), (self.n,)).copy()
        self.p = np.broadcast_to(np.asarray(p, dtype=float), (self.n,)).copy()
        self.valid = params.validated()
        self.tau = self.valid.tau
        self.rest = self.system.CreateDefaultContext().get_continuous_state_vector().CopyToVector()

    def context(self, g: np.ndarray, r: np.ndarray | None = None):
        context = self.system.CreateDefaultContext()
        fix_inputs(self.system, context, a_AD=self.a_AD, g=g,
                   r=self.r if r is None else r, p=self.p)
        return context

    def settle(self, context, x0: np.ndarray, *, stage: int, rest_tolerance: float = 1e-7,
               max_time: float | None = None) -> tuple[np.ndarray, list[Event], float]:
        """Simulates from ``x0`` until ``max |tau du/dt| < rest_tolerance``; returns the final
        state, the crossings of :data:`ON_THRESHOLD` on the way and the time it took."""
        n, beta, names = self.n, self.params.beta, self.names
        tau_max = float(self.tau.max())
        max_time = 100.0 * tau_max if max_time is None else max_time
        context.SetTime(0.0)
        context.SetContinuousState(x0)
        simulator = Simulator(self.system, context)
        integrator = simulator.get_mutable_integrator()
        integrator.set_target_accuracy(1e-6)
        integrator.set_maximum_step_size(0.25 * float(self.tau.min()))
        last = {"t": 0.0, "o": sigmoid(np.asarray(x0[:n]), beta)}
        events: list[tuple[float, int, str]] = []

        def monitor(ctx):
            t = ctx.get_time()
            o = sigmoid(ctx.get_continuous_state_vector().CopyToVector()[:n], beta)
            o0 = last["o"]
            for i in np.flatnonzero((o > ON_THRESHOLD) != (o0 > ON_THRESHOLD)):
                # Linear interpolation between the steps on either side of the crossing.
                t_cross = last["t"] + (ON_THRESHOLD - o0[i]) / (o[i] - o0[i]) * (t - last["t"])
                events.append((t_cross, int(i), "on" if o[i] > ON_THRESHOLD else "off"))
            last["t"], last["o"] = t, o
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)
        simulator.Initialize()
        while True:
            simulator.AdvanceTo(context.get_time() + 2.0 * tau_max)
            xdot = self.system.EvalTimeDerivatives(context).CopyToVector()
            if np.max(np.abs(xdot[:n] * self.tau)) < rest_tolerance:
                break
            if context.get_time() >= max_time:
                break
        x = context.get_continuous_state_vector().CopyToVector()
        events.sort()
        return x, [Event(names[i], kind, stage, float(t)) for t, i, kind in events], float(
            context.get_time()
        )

    def evaluate(self, context, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f(u), s and the (6, N) stimulus terms at state ``x``."""
        work = context.Clone()
        work.SetContinuousState(x)
        activation = self.system.GetOutputPort("child_activation").Eval(work)
        stimulus = self.system.GetOutputPort("stimulus").Eval(work)
        terms = self.system.GetOutputPort("stimulus_terms").Eval(work).reshape(
            len(STIMULUS_TERM_NAMES), self.n
        )
        return np.array(activation), np.array(stimulus), np.array(terms)

    def broken_symmetry(self, g, r, x0: np.ndarray, on: np.ndarray) -> tuple[str, str] | None:
        """Two children that the network cannot tell apart (swapping them leaves W_i, W_g,
        tau, the inputs and the start state unchanged) yet that end one on and one off: the
        symmetric start can only have been broken by rounding, so the outcome is a tie."""
        n, v = self.n, self.valid
        for i, j in itertools.combinations(range(n), 2):
            if on[i] == on[j]:
                continue
            perm = np.arange(n)
            perm[[i, j]] = perm[[j, i]]
            same = (
                np.array_equal(v.W_i[np.ix_(perm, perm)], v.W_i)
                and np.array_equal(v.W_g[np.ix_(perm, perm)], v.W_g)
                and v.tau[i] == v.tau[j] and g[i] == g[j] and r[i] == r[j]
                and self.p[i] == self.p[j]
                and np.allclose(x0[[i, n + i]], x0[[j, n + j]], rtol=0.0, atol=1e-9)
            )
            if same:
                return self.names[i], self.names[j]
        return None

    def rest_point(self, context, x0: np.ndarray, stage: int):
        """Simulates to rest from ``x0`` and returns (fixed point, events, settle time)."""
        x, events, t = self.settle(context, x0, stage=stage)
        fp = polish_fixed_point(self.system, context, x)
        if fp is None:  # Newton failed from the simulated rest state: classify it as it is.
            fp = classify_fixed_point(self.system, context, x)
        return fp, events, t


def _margins(names, on, stimulus, folds) -> dict[str, float]:
    s_lower, s_upper = folds
    return {
        name: float(s - s_lower) if is_on else float(s_upper - s)
        for name, is_on, s in zip(names, on, stimulus, strict=True)
    }


def _fmt(w: float) -> str:
    return f"{w:+g}"


def _holds_off(params: ActivationDynamicsParams, valid, stage: Stage, i: int,
               never_on: tuple[str, ...] = ()) -> list[str]:
    """Why child i is off at ``stage``: the stimulus terms that keep it below s_upper."""
    names = params.children
    reasons = []
    for j in range(valid.n):
        w = valid.W_g[i, j]
        if w < 0 and stage.goal_distance[j] > 0:
            why = f"{names[j]} never comes on" if names[j] in never_on else "not reached"
            reasons.append(f"waits for the goal of {names[j]} (W_g {_fmt(w)}; {why})")
    for k in range(valid.n):
        w = valid.W_i_offdiag[i, k]
        if w < 0 and stage.activation[k] > ON_THRESHOLD:
            reasons.append(f"held off by {names[k]} (W_i {_fmt(w)})")
    labels = {"responsibility": "low responsibility", "prediction_error": "prediction error",
              "predicted_cost": "predicted cost"}
    for term, label in labels.items():
        value = stage.terms[STIMULUS_TERM_NAMES.index(term), i]
        if value < -1e-9:
            reasons.append(f"{label} ({value:+.2f})")
    return reasons


def _stage_problems(params, valid, folds, stages: list[Stage], seen: set) -> list[Problem]:
    """The early_start and excitation diagnostics of the latest stage."""
    names = params.children
    stage = stages[-1]
    before = set(stages[-2].on) if len(stages) > 1 else set()
    problems = []
    for i, name in enumerate(names):
        if name not in stage.on:
            continue
        if name not in before:
            for j in range(valid.n):
                w = valid.W_g[i, j]
                if w == 0 or stage.goal_distance[j] == 0 or j == i:
                    continue
                why = ("the coupling excites while the goal is not reached; a wait needs a "
                       "negative weight" if w > 0 else "the wait is too weak to hold it off")
                excitatory = [
                    f"W_i[{name}][{names[k]}] = {_fmt(valid.W_i_offdiag[i, k])}"
                    for k in range(valid.n) if valid.W_i_offdiag[i, k] > 0
                ]
                if excitatory:
                    why += "; it also receives the excitatory " + ", ".join(excitatory)
                problems.append(Problem(
                    stage.index, name, "early_start",
                    f"stage {stage.index}: {name} comes on while the goal of {names[j]} is "
                    f"not reached (W_g[{name}][{names[j]}] = {_fmt(w)}: {why})",
                    (names[j],),
                ))
        s = stage.stimulus[i]
        contributions = [
            (f"W_i[{name}][{names[k]}]", names[k], names[k], valid.W_i_offdiag[i, k],
             valid.W_i_offdiag[i, k] * stage.activation[k])
            for k in range(valid.n) if valid.W_i_offdiag[i, k] > 0
        ] + [
            (f"W_g[{name}][{names[j]}]", names[j], f"the goal distance of {names[j]}",
             valid.W_g[i, j], valid.W_g[i, j] * stage.goal_distance[j])
            for j in range(valid.n) if valid.W_g[i, j] > 0
        ]
        for key, other, source, w, term in contributions:
            if key in seen or not s - 2.0 * term < folds[0]:
                continue
            seen.add(key)
            problems.append(Problem(
                stage.index, name, "excitation",
                f"stage {stage.index}: {name} is on only through the excitation {term:+.2f} "
                f"from {source} ({key} = {_fmt(w)}); with an inhibitory sign it would switch "
                f"off",
                (other,),
            ))
    return problems


def _deadlock_problems(params, valid, folds, stages: tuple[Stage, ...],
                       never_on: tuple[str, ...]) -> list[Problem]:
    """Where each child that never comes on is lost.

    A child whose own inputs would let it start (its stimulus without the recurrent term is
    above s_upper: its goals are reached) but that another child holds off is reported at the
    first such stage; a child that only ever waits for goals is reported at the last stage,
    with the goals it waits for.
    """
    names = params.children
    recurrent = STIMULUS_TERM_NAMES.index("recurrent")
    final = stages[-1]
    problems = []
    if not final.on:
        problems.append(Problem(
            final.index, "", "waiting",
            f"stage {final.index}: no child is on and the goal of {names[-1]} is not reached",
        ))
    for c in never_on:
        i = names.index(c)
        for stage in stages:
            ready = stage.stimulus[i] - stage.terms[recurrent, i]
            if ready > folds[1]:
                holders = tuple(
                    names[k] for k in range(valid.n)
                    if valid.W_i_offdiag[i, k] < 0 and stage.activation[k] > ON_THRESHOLD
                )
                how = "; ".join(r for r in _holds_off(params, valid, stage, i) if "held off" in r)
                problems.append(Problem(
                    stage.index, c, "held_off",
                    f"stage {stage.index}: {c} could start (without the other neurons its "
                    f"stimulus would be {ready:+.2f}, above s_upper = {folds[1]:+.2f}) but is "
                    f"{how or 'held off'}, and it never comes on",
                    holders,
                ))
                break
        else:
            reasons = _holds_off(params, valid, final, i, never_on)
            goals = tuple(names[j] for j in range(valid.n)
                          if valid.W_g[i, j] < 0 and final.goal_distance[j] > 0)
            problems.append(Problem(
                final.index, c, "waiting",
                f"stage {final.index}: {c} never comes on (stimulus {final.stimulus[i]:+.2f}, "
                f"below s_upper = {folds[1]:+.2f}): "
                f"{'; '.join(reasons) or 'nothing inhibits it, yet its stimulus is too low'}",
                goals,
            ))
    return problems


def walk_sequence(
    params: ActivationDynamicsParams,
    *,
    name: str = "",
    goal_memory: str = "active",
    a_AD: float = 1.0,
    responsibility: float | Sequence[float] = 1.0,
    prediction_error: float | Sequence[float] = 0.0,
) -> SequenceAnalysis:
    """Walks the stages of a sequence skill's activation dynamics (see the module docstring).

    Args:
        params: the skill's activation dynamics.
        name: the skill's name, for the results.
        goal_memory: ``"active"`` (only the children on at the previous stage have reached
            their goals) or ``"latched"`` (a goal once reached stays reached).
        a_AD: the activation the skill receives from its parent.
        responsibility, prediction_error: each child's r and p (one value for all, or N).

    Raises:
        ValueError: for invalid parameters, an unknown ``goal_memory`` or monostable neurons.
    """
    if goal_memory not in GOAL_MEMORIES:
        raise ValueError(f"goal_memory: expected one of {list(GOAL_MEMORIES)}, got "
                         f"{goal_memory!r}")
    valid = params.validated()
    folds = fold_stimuli(params)
    net = _Network(params, a_AD=a_AD, r=responsibility, p=prediction_error)
    n, names = net.n, net.names

    reached = np.zeros(n, dtype=bool)
    x = net.rest
    on_before = np.zeros(n, dtype=bool)
    starts: dict[tuple, int] = {}
    stages: list[Stage] = []
    problems: list[Problem] = []
    seen: set = set()
    ever_on = np.zeros(n, dtype=bool)
    outcome, cycle = "complete", None
    # Each stage starts from a different (goals, children on) pair, or the walk cycles; the
    # bound is never reached, it only guards the loop.
    for k in range(2 ** min(2 * n, 16) + 1):
        g = np.where(reached, 0.0, 1.0)
        key = (tuple(g), tuple(on_before))
        if key in starts:
            outcome, cycle = "cycle", (starts[key], k)
            problems.append(Problem(
                k, "", "cycle",
                f"stage {k} would repeat stage {starts[key]} (the same goals reached and the "
                f"same children on): the skill cycles for ever",
            ))
            break
        starts[key] = k
        context = net.context(g)
        fp, events, t_settle = net.rest_point(context, x, stage=k)
        activation, stimulus, terms = net.evaluate(context, fp.x)
        on = activation > ON_THRESHOLD
        stages.append(Stage(
            index=k, goal_distance=g, fixed_point=fp, activation=activation,
            stimulus=stimulus, terms=terms,
            on=tuple(c for c, b in zip(names, on, strict=True) if b),
            off=tuple(c for c, b in zip(names, on, strict=True) if not b),
            events=tuple(events), margins=_margins(names, on, stimulus, folds),
            settle_time=t_settle,
        ))
        problems += _stage_problems(params, valid, folds, stages, seen)
        ever_on |= on
        tie = net.broken_symmetry(g, net.r, x, on)
        if not fp.stable or tie:
            outcome = "tie"
            rivals = tie or tuple(c for c, o in zip(names, activation, strict=True)
                                  if 0.05 < o < 0.95)
            problems.append(Problem(
                k, rivals[0] if rivals else "", "tie",
                f"stage {k}: {tie[0]} and {tie[1]} have the same weights and inputs, yet one "
                f"ends on and one off: rounding decides which" if tie else
                f"stage {k}: the network comes to rest at an unstable fixed point (max Re "
                f"lambda = {max(fp.eigenvalues.real):+.3g} /s): which of "
                f"{', '.join(rivals)} wins is decided by noise",
                tuple(rivals[1:]),
            ))
            break
        if not on.any() and not ever_on[-1]:
            outcome = "deadlock"
            break
        next_reached = (reached | on) if goal_memory == "latched" else on.copy()
        if np.array_equal(next_reached, reached):
            # The next stage would run with the same inputs from this fixed point: at rest.
            outcome = "complete" if ever_on.all() else "deadlock"
            break
        reached, on_before, x = next_reached, on, fp.x

    stages = tuple(stages)
    never_on = tuple(c for c, b in zip(names, ever_on, strict=True) if not b)
    if outcome == "deadlock":
        problems += _deadlock_problems(params, valid, folds, stages, never_on)
    problems.sort(key=lambda q: q.stage)
    return SequenceAnalysis(
        skill=name, params=params, goal_memory=goal_memory, fold_stimuli=folds,
        stages=stages, outcome=outcome, cycle=cycle, never_on=never_on,
        problems=tuple(problems),
    )


# ------------------------------------------------------------------------------ competition


@dataclass(frozen=True)
class CompetitionPoint:
    """The competition at one responsibility vector.

    Attributes:
        responsibility: (N,) the children's r.
        on: the children on at the fixed point reached from rest.
        winner: the only child on, or None (none on, several on, or a tie).
        tie: the network came to rest at a saddle, or two children that it cannot tell apart
            ended in different states (rounding chose).
        fixed_point, activation, stimulus: as for a :class:`Stage`.
        margins: child -> margin to the fold that would flip it.
    """

    responsibility: np.ndarray
    on: tuple[str, ...]
    winner: str | None
    tie: bool
    fixed_point: NetworkFixedPoint
    activation: np.ndarray
    stimulus: np.ndarray
    margins: dict[str, float]

    @property
    def outcome(self) -> str:
        """``"winner"``, ``"none"``, ``"several"`` or ``"tie"``."""
        if self.tie:
            return "tie"
        return "winner" if self.winner else ("none" if not self.on else "several")

    @property
    def smallest_margin(self) -> float:
        return min(self.margins.values())


@dataclass(frozen=True)
class CompetitionAnalysis:
    """Which child a competitive skill switches on, over a grid of responsibilities."""

    skill: str
    params: ActivationDynamicsParams
    levels: tuple[float, ...]
    fold_stimuli: tuple[float, float]
    points: tuple[CompetitionPoint, ...]

    @property
    def children(self) -> list[str]:
        return list(self.params.children)

    @property
    def deadlock(self) -> bool:
        return False

    @property
    def ok(self) -> bool:
        return True

    @property
    def smallest_margin(self) -> float:
        """The smallest margin over the grid points with a single winner (NaN if none)."""
        return min((q.smallest_margin for q in self.points if q.winner), default=float("nan"))

    def wins(self) -> dict[str, int]:
        """How many grid points each child wins, and how many end with none, several or a
        tie."""
        counts = {c: sum(q.winner == c for q in self.points) for c in self.children}
        for outcome in ("none", "several", "tie"):
            counts[outcome] = sum(q.outcome == outcome for q in self.points)
        return counts

    def to_dict(self) -> dict:
        """The results as a JSON-ready dict (``deadlock`` is always false: a competition has no
        sequence to block)."""
        names = self.children
        return {
            "skill": self.skill,
            "aggregation": self.params.aggregation,
            "children": names,
            "method": METHOD.replace("the previous stage's fixed point", "rest"),
            "fold_stimuli": {"s_lower": self.fold_stimuli[0], "s_upper": self.fold_stimuli[1]},
            "levels": list(self.levels),
            "grid": [
                {
                    "responsibility": dict(zip(names, map(float, q.responsibility),
                                               strict=True)),
                    "on": list(q.on),
                    "winner": q.winner,
                    "outcome": q.outcome,
                    "fixed_point": _fixed_point_dict(q.fixed_point, names, q.activation,
                                                     q.stimulus),
                    "margins": dict(q.margins),
                    "smallest_margin": q.smallest_margin,
                }
                for q in self.points
            ],
            "wins": self.wins(),
            "smallest_margin": self.smallest_margin,
            "deadlock": False,
        }


def analyse_competition(
    params: ActivationDynamicsParams,
    *,
    name: str = "",
    levels: Sequence[float] = (0.0, 0.25, 0.5, 0.75, 1.0),
    a_AD: float = 1.0,
) -> CompetitionAnalysis:
    """The winner of a competitive skill at every responsibility vector of a grid.

    For every combination of ``levels`` (one per child, ``len(levels) ** N`` points, the last
    child's varying fastest), the network starts at rest with ``a_AD``, ``g = 1``, ``p = 0``
    and those responsibilities and is simulated to rest (as a stage of
    :func:`walk_sequence`). Where children with the same weights have the same
    responsibility, the network is symmetric and the point is a tie.

    Raises:
        ValueError: for invalid parameters, levels outside [0, 1] or monostable neurons.
    """
    levels = tuple(float(v) for v in levels)
    if not levels or any(not 0.0 <= v <= 1.0 for v in levels):
        raise ValueError(f"levels: expected responsibilities in [0, 1], got {list(levels)}")
    params.validated()
    folds = fold_stimuli(params)
    net = _Network(params, a_AD=a_AD, r=1.0, p=0.0)
    names = net.names
    g = np.ones(net.n)
    points = []
    for r in itertools.product(levels, repeat=net.n):
        r = np.array(r)
        context = net.context(g, r)
        fp, _, _ = net.rest_point(context, net.rest, stage=0)
        activation, stimulus, _ = net.evaluate(context, fp.x)
        on = activation > ON_THRESHOLD
        on_names = tuple(c for c, b in zip(names, on, strict=True) if b)
        tie = not fp.stable or net.broken_symmetry(g, r, net.rest, on) is not None
        points.append(CompetitionPoint(
            responsibility=r, on=on_names,
            winner=on_names[0] if len(on_names) == 1 and not tie else None, tie=tie,
            fixed_point=fp, activation=activation, stimulus=stimulus,
            margins=_margins(names, on, stimulus, folds),
        ))
    return CompetitionAnalysis(skill=name, params=params, levels=levels, fold_stimuli=folds,
                               points=tuple(points))


def analyse_skill(
    params: ActivationDynamicsParams, *, name: str = "", **kwargs
) -> SequenceAnalysis | CompetitionAnalysis:
    """:func:`walk_sequence` for ``aggregation: sequence``, else :func:`analyse_competition`
    (keyword arguments go to the one that runs)."""
    if params.aggregation == "sequence":
        return walk_sequence(params, name=name, **kwargs)
    return analyse_competition(params, name=name, **kwargs)


__all__ = [
    "GOAL_MEMORIES",
    "METHOD",
    "ON_THRESHOLD",
    "OUTCOMES",
    "CompetitionAnalysis",
    "CompetitionPoint",
    "Event",
    "Problem",
    "SequenceAnalysis",
    "Stage",
    "analyse_competition",
    "analyse_skill",
    "fold_stimuli",
    "walk_sequence",
]
