"""Imitation of a sequence: a skill's W_i, W_g and tau fitted to a demonstrated timeline.

The paper closes with "learning such systems is a parametric learning problem"; this is
that problem for one sequence skill (:func:`learn_sequence`), in four steps:

1. **Relations from the demonstrated order** (:func:`derive_relations`), the sentences of
   ``drake-hds compile``: a child X that comes on after the skill's start *starts when* the
   children reach their goals that are on when X comes on, have reached their goals by then,
   and have no other child come on between their goal and X's start (the goals X waited for,
   not older ones); a child X that goes off within ``window`` of a child Y's start *stops when
   Y starts*, and, once Y goes off while X is still to stay off, *waits while* the child then
   on that runs longest runs; two children on together for longer than ``window`` *run
   together* (a check, no weight).
2. **The start**: :func:`~drake_hds.skills.compile.compile_precedence` of those relations with
   the spec's neuron parameters. A refusal (a relation that cannot be realised) refuses the
   learning with compile's reason.
3. **The fit**: the entries of W_i and W_g that compile set (its sign structure: every
   learned weight stays in [:data:`WEIGHT_BOUND`, 0], inhibitions inhibit and waits wait) and
   one tau per neuron (in :data:`TAU_BOUNDS`) minimise the squared event-time errors, in
   units of :data:`TIME_SCALE`, plus a regulariser ``regularization`` times the squared
   relative change from compile's values. The skill's activation dynamics run alone on the
   demonstration's time grid with its a, g, r, p (C = 0): exponential-Euler steps of paper
   Eq. 3-12, as the discrete ActivationDynamics steps, written for numpy arrays of floats or
   of Drake's ``AutoDiffXd``. An event's time is the crossing of its level (0.6 up for on,
   0.4 down for off) found by linear interpolation between the two samples around it, which
   is differentiable in the parameters, so the cost's gradient is exact (AutoDiffXd, one
   derivative per parameter) and the fit is a bounded nonlinear program solved by SNOPT (or
   IPOPT) through ``pydrake.solvers.MathematicalProgram``. An event the rollout misses costs
   the time from the demonstrated one to the end, plus one second per unit of activation
   short of the level, so a missing crossing is pulled in as well.
4. **The certificate**: :func:`~drake_hds.skills.analysis.walk_sequence` of the learned
   weights must be complete, with the demonstrated order (a child that comes on before
   another in the demonstration comes on at the same or an earlier stage), the demonstrated
   children on at the end, and every margin at every stage at least ``margin`` (compile's
   0.2 stimulus units). A fit that fails any of these is refused with its reasons.

Why event times and not activation curves: a timeline has only event times, and a run's
activations between its events are the neuron's own switching curve (its shape fixed by
tau and beta): matching whole curves would weigh the long plateaus, which carry no
information about the order, as much as the switches, which do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_hds.learning.demonstration import OFF_LEVEL, ON_LEVEL, Demonstration
from drake_hds.neural import ActivationDynamicsParams
from drake_hds.skills.analysis import SequenceAnalysis, walk_sequence
from drake_hds.skills.compile import (
    NEURON_FIELDS,
    PrecedenceSpec,
    compile_precedence,
    parse_relation,
)

#: The time unit of the event errors in the cost [s].
TIME_SCALE = 0.01
#: The most negative learned weight (W_i and W_g entries stay in [WEIGHT_BOUND, 0]).
WEIGHT_BOUND = -8.0
#: Bounds of a learned time constant [s].
TAU_BOUNDS = (0.02, 1.0)
#: Default weight of the regulariser towards compile's parameters.
DEFAULT_REGULARIZATION = 0.1
#: Default margin floor of the certificate (compile's).
DEFAULT_MARGIN = 0.2
#: Default window [s] within which a child's off follows the start that switches it off.
DEFAULT_WINDOW = 0.3
#: A recorded goal distance (signals.npz) at or below this counts as reached when the
#: relations are read from the order: a successor starts on a goal distance that is small,
#: not 0 (Fingers-Close of diagrams/grasp_box.yaml starts once Grasp's g is below 0.65). The
#: fit itself runs on the recorded g.
GOAL_REACHED = 0.5


@dataclass(frozen=True)
class EventFit:
    """One demonstrated event and its time in a rollout [s] (None: it does not happen)."""

    child: str
    event: str
    demonstrated: float | None
    learned: float | None
    initial: float | None

    @property
    def error(self) -> float | None:
        if self.demonstrated is None or self.learned is None:
            return None if self.demonstrated == self.learned else math.inf
        return self.learned - self.demonstrated


@dataclass(frozen=True)
class LearnedSequence:
    """The result of :func:`learn_sequence`.

    Attributes:
        skill: the skill's name.
        demonstration: what was imitated.
        relations: the precedence relations read from the demonstrated order.
        initial: compile's parameters (the start of the fit).
        params: the learned parameters.
        parameters: name -> (initial, learned, lower bound, upper bound) of each fitted one.
        events: every event, demonstrated against learned and initial.
        cost: the cost at the start and at the end.
        solver: the solver's name and result.
        analysis: the stage walk of the learned parameters.
        margin: the margin floor.
        refusals: why the result is not certified (empty when it is).
    """

    skill: str
    demonstration: Demonstration
    relations: tuple[str, ...]
    initial: ActivationDynamicsParams
    params: ActivationDynamicsParams
    parameters: dict[str, tuple[float, float, float, float]]
    events: tuple[EventFit, ...]
    cost: tuple[float, float]
    solver: dict
    analysis: SequenceAnalysis | None
    margin: float
    refusals: tuple[str, ...] = field(default_factory=tuple)
    rollouts: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return not self.refusals

    @property
    def max_error(self) -> float:
        errors = [abs(e.error) for e in self.events if e.error is not None]
        return max(errors, default=0.0)


class LearningRefusedError(Exception):
    """Learning is refused before any fit (compile cannot realise the demonstrated order)."""


# ------------------------------------------------------------------ relations from the order


def goal_times(demo: Demonstration) -> dict[str, float | None]:
    """child -> when its goal is reached: the timeline's ``goal``, or for recorded signals
    the first sample after its on at which g <= :data:`GOAL_REACHED` (None: never)."""
    result = {}
    for i, c in enumerate(demo.children):
        e = demo.times[c]
        if demo.activation is None:
            result[c] = e.goal
            continue
        after = np.flatnonzero((demo.t >= e.on) & (demo.g[i] <= GOAL_REACHED))
        result[c] = float(demo.t[after[0]]) if after.size else None
    return result


def _on_at(e, t: float) -> bool:
    return e.on <= t and (e.off is None or e.off > t)


def derive_relations(demo: Demonstration, *, window: float = DEFAULT_WINDOW) -> list[str]:
    """The precedence sentences of the demonstrated order (see the module docstring)."""
    times, goals = demo.times, goal_times(demo)
    children = list(demo.children)
    starts = sorted(e.on for e in times.values())
    relations: list[str] = []
    for x in children:
        ex = times[x]
        if ex.on <= demo.activation_time + window:
            continue
        waits = []
        for a in children:
            ea, ga = times[a], goals[a]
            if a == x or ga is None or ga > ex.on or not _on_at(ea, ex.on):
                continue
            if any(ga < s < ex.on for s in starts if s != ex.on):
                continue
            waits.append(a)
        if len(waits) == 1:
            relations.append(f"{x} starts when {waits[0]} reaches its goal")
        elif waits:
            relations.append(f"{x} starts when {', '.join(waits[:-1])} and {waits[-1]} "
                             f"reach their goals")
    for x in children:
        ex = times[x]
        if ex.off is None:
            continue
        earlier = [y for y in children if y != x and ex.on < times[y].on <= ex.off]
        if not earlier:
            continue
        y = max(earlier, key=lambda c: times[c].on)
        if ex.off - times[y].on > window:
            continue
        relations.append(f"{x} stops when {y} starts")
        inhibitor = y
        while times[inhibitor].off is not None:
            t = times[inhibitor].off
            on = [z for z in children if z not in (x, inhibitor) and _on_at(times[z], t)
                  and times[z].on >= ex.off]
            if not on:
                break
            inhibitor = max(on, key=lambda c: math.inf if times[c].off is None
                            else times[c].off)
            relations.append(f"{x} waits while {inhibitor} runs")
    for k, x in enumerate(children):
        for y in children[k + 1:]:
            ex, ey = times[x], times[y]
            start = max(ex.on, ey.on)
            end = min(demo.duration if ex.off is None else ex.off,
                      demo.duration if ey.off is None else ey.off)
            if end - start > window:
                relations.append(f"{x} and {y} run together")
    return relations


# ----------------------------------------------------------------------- the rollout and cost


@dataclass(frozen=True)
class _Layout:
    """Which parameters are fitted: the (i, j) of W_i and W_g that compile set, and tau."""

    n: int
    w_i: tuple[tuple[int, int], ...]
    w_g: tuple[tuple[int, int], ...]

    @property
    def size(self) -> int:
        return len(self.w_i) + len(self.w_g) + self.n

    def names(self, children) -> list[str]:
        return ([f"W_i[{children[i]}][{children[j]}]" for i, j in self.w_i]
                + [f"W_g[{children[i]}][{children[j]}]" for i, j in self.w_g]
                + [f"tau[{c}]" for c in children])

    def vector(self, p: ActivationDynamicsParams) -> np.ndarray:
        v = p.validated()
        return np.array([v.W_i[i, j] for i, j in self.w_i] + [v.W_g[i, j] for i, j in self.w_g]
                        + list(v.tau))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        k = len(self.w_i) + len(self.w_g)
        lower = np.array([WEIGHT_BOUND] * k + [TAU_BOUNDS[0]] * self.n)
        upper = np.array([0.0] * k + [TAU_BOUNDS[1]] * self.n)
        return lower, upper

    def matrices(self, theta, w0: float):
        """(W_i, W_g, tau) of a parameter vector of floats or AutoDiffXd."""
        dtype = float if theta.dtype != object else object
        W_i = np.zeros((self.n, self.n), dtype=dtype)
        W_g = np.zeros((self.n, self.n), dtype=dtype)
        for i in range(self.n):
            W_i[i, i] = w0
        k = 0
        for i, j in self.w_i:
            W_i[i, j] = theta[k]
            k += 1
        for i, j in self.w_g:
            W_g[i, j] = theta[k]
            k += 1
        return W_i, W_g, theta[k:]

    def params(self, base: ActivationDynamicsParams, theta: np.ndarray
               ) -> ActivationDynamicsParams:
        W_i, W_g, tau = self.matrices(np.asarray(theta, dtype=float), base.w0)
        return ActivationDynamicsParams(**{
            **base.__dict__, "W_i": [[float(w) for w in row] for row in W_i],
            "W_g": [[float(w) for w in row] for row in W_g], "tau": [float(t) for t in tau]})


#: The step of the fit's rollout [s] (Heun's method: event times within about 1 ms of
#: a 1 ms step's at tau = 0.15 s).
ROLLOUT_STEP = 0.01
#: How long the rollout runs past the last demonstrated event [s].
HORIZON_AFTER = 1.0


def on_grid(demo: Demonstration, step: float = ROLLOUT_STEP) -> Demonstration:
    """The demonstration on the rollout's grid: samples every ``step`` up to
    :data:`HORIZON_AFTER` past its last event (or its end), its a, g, r, p (and activation)
    linearly interpolated."""
    last = max(v for e in demo.times.values() for v in (e.on, e.off) if v is not None)
    end = min(demo.duration, last + HORIZON_AFTER)
    t = np.arange(0.0, end + 0.5 * step, step)

    def resample(x):
        return np.array([np.interp(t, demo.t, row) for row in np.atleast_2d(x)])

    return Demonstration(
        source=demo.source, skill=demo.skill, children=demo.children, times=demo.times, t=t,
        a=resample(demo.a)[0], g=resample(demo.g), r=resample(demo.r), p=resample(demo.p),
        activation=None if demo.activation is None else resample(demo.activation),
        activation_time=demo.activation_time)


def rollout(theta, layout: _Layout, base: ActivationDynamicsParams,
            demo: Demonstration) -> np.ndarray:
    """(N, T) child activations f(u) of the skill's activation dynamics run alone on the
    demonstration's grid with its a, g, r, p (C = 0), from rest (u = h), for a parameter
    vector of floats or AutoDiffXd: Heun's method (explicit trapezoidal, second order) on
    paper Eq. 3-12, the inputs linear between samples."""
    W_i, W_g, tau = layout.matrices(theta, base.w0)
    h, beta, kappa = base.h, base.beta, base.kappa
    t, n = demo.t, layout.n
    # The inputs' part of the stimulus, (N, T): base excitation, responsibility, prediction
    # error and the goal distances (W_g is fitted: its terms are kept per entry).
    fixed = h - base.w_r * (1.0 - demo.r) - base.w_p * demo.p + base.w_e * demo.a
    goal = demo.g
    recurrent = [[(j, W_i[i, j]) for j in range(n) if j != i and (i, j) in layout.w_i]
                 for i in range(n)]
    waits = [[(j, W_g[i, j]) for j in range(n) if (i, j) in layout.w_g] for i in range(n)]
    inv_tau = 1.0 / tau
    w0 = base.w0

    def rate(u, k):
        f = 0.5 + 0.5 * np.tanh(0.5 * beta * u)
        du = []
        for i in range(n):
            s = fixed[i, k] + w0 * f[i]
            for j, w in recurrent[i]:
                s = s + w * f[j]
            for j, w in waits[i]:
                s = s + w * goal[j, k]
            du.append((s - u[i] - kappa * u[i] * u[i] * u[i]) * inv_tau[i])
        return np.array(du, dtype=u.dtype), f

    u = np.full(n, h, dtype=object if theta.dtype == object else float)
    if theta.dtype == object:
        u = u + 0.0 * tau  # AutoDiffXd entries from the start
    out = np.empty((n, t.size), dtype=u.dtype)
    for k in range(t.size - 1):
        dt = t[k + 1] - t[k]
        k1, f = rate(u, k)
        out[:, k] = f
        k2, _ = rate(u + dt * k1, k + 1)
        u = u + 0.5 * dt * (k1 + k2)
    out[:, -1] = 0.5 + 0.5 * np.tanh(0.5 * beta * u)
    return out


def _crossing(t: np.ndarray, f, level: float, rising: bool, start: int = 0):
    """(index k, time) of the first crossing of ``level`` at or after sample ``start``,
    linearly interpolated between samples k - 1 and k, or (None, None)."""
    values = np.array([_value(x) for x in f])
    past = values > level if rising else values < level
    found = np.flatnonzero(past[start:])
    if not found.size:
        return None, None
    k = start + int(found[0])
    if k == 0:
        return 0, f[0] * 0.0 + t[0]
    a, b = f[k - 1], f[k]
    return k, t[k - 1] + (level - a) / (b - a) * (t[k] - t[k - 1])


def event_times(demo: Demonstration, activation) -> dict[tuple[str, str], object]:
    """(child, "on" | "off") -> the first on and the first off after it in a rollout (a float
    or AutoDiffXd), or None where there is none."""
    result = {}
    for i, c in enumerate(demo.children):
        k, t_on = _crossing(demo.t, activation[i], ON_LEVEL, True)
        result[(c, "on")] = t_on
        result[(c, "off")] = (None if k is None else
                              _crossing(demo.t, activation[i], OFF_LEVEL, False, k)[1])
    return result


def _residuals(demo: Demonstration, activation) -> list:
    """The event-time errors in units of :data:`TIME_SCALE` (see the module docstring)."""
    times = event_times(demo, activation)
    end = demo.t[-1]
    residuals = []
    for i, c in enumerate(demo.children):
        e = demo.times[c]
        row = activation[i]
        t_on = times[(c, "on")]
        if t_on is None:
            peak = max(row, key=_value)
            residuals.append((end + (ON_LEVEL - peak) - e.on) / TIME_SCALE)
            if e.off is not None:
                residuals.append((end - e.off) / TIME_SCALE)
            continue
        residuals.append((t_on - e.on) / TIME_SCALE)
        t_off = times[(c, "off")]
        if e.off is not None:
            if t_off is None:
                low = min(row[int(np.searchsorted(demo.t, _value(t_on))):], key=_value)
                residuals.append((end + (low - OFF_LEVEL) - e.off) / TIME_SCALE)
            else:
                residuals.append((t_off - e.off) / TIME_SCALE)
        elif t_off is not None:
            residuals.append((end - t_off) / TIME_SCALE)
    return residuals


def _value(x) -> float:
    return float(x.value()) if hasattr(x, "value") else float(x)


# ----------------------------------------------------------------------------- the learning


def initial_params(spec_entry: ActivationDynamicsParams, demo: Demonstration, *,
                   window: float = DEFAULT_WINDOW, margin: float = DEFAULT_MARGIN,
                   skill: str = "") -> tuple[list[str], ActivationDynamicsParams]:
    """(relations, compile's parameters) of the demonstrated order, with the neuron
    parameters of the spec's entry.

    Raises:
        LearningRefusedError: naming the relation that compile cannot realise.
    """
    relations = derive_relations(demo, window=window)
    children = list(demo.children)
    neurons = {name: getattr(spec_entry, name) for name in NEURON_FIELDS}
    spec = PrecedenceSpec(skill=skill or "skill", children=children, relations=relations,
                          margin=margin, goals="active",
                          **{**neurons, "tau": list(spec_entry.tau)})
    parsed = [parse_relation(text, k, children) for k, text in enumerate(relations)]
    compiled = compile_precedence(spec, parsed, margin=margin)
    if not compiled.ok:
        raise LearningRefusedError(
            f"the demonstrated order of {skill} cannot be realised: "
            f"{compiled.refusals[0].message} (relations read from the demonstration: "
            f"{'; '.join(relations)})")
    base = ActivationDynamicsParams(**{
        **spec_entry.__dict__, "W_i": compiled.params.W_i, "W_g": compiled.params.W_g,
        "children": children})
    return relations, base


def _layout(p: ActivationDynamicsParams) -> _Layout:
    v = p.validated()
    n = v.n
    w_i = tuple((i, j) for i in range(n) for j in range(n) if i != j and v.W_i[i, j] != 0)
    w_g = tuple((i, j) for i in range(n) for j in range(n) if v.W_g[i, j] != 0)
    return _Layout(n=n, w_i=w_i, w_g=w_g)


def certify(params: ActivationDynamicsParams, demo: Demonstration, *, skill: str,
            margin: float) -> tuple[SequenceAnalysis, list[str]]:
    """The stage walk of ``params`` and the reasons it does not certify the demonstration
    (see the module docstring)."""
    analysis = walk_sequence(params, name=skill, goal_memory="active")
    reasons = []
    if not analysis.ok:
        problem = analysis.problems[0].message if analysis.problems else ""
        reasons.append(f"the learned weights' stage walk is a {analysis.outcome}"
                       f"{': ' + problem if problem else ''}")
    first = analysis.first_on_stage
    times = demo.times
    for x in demo.children:
        for y in demo.children:
            if (times[x].on < times[y].on and x in first and y in first
                    and first[x] > first[y]):
                reasons.append(
                    f"{x} comes on before {y} in the demonstration ({times[x].on:.3f} s, "
                    f"{times[y].on:.3f} s) but at a later stage of the walk ({first[x]} > "
                    f"{first[y]})")
    if analysis.stages:
        end = set(analysis.stages[-1].on)
        if end != demo.on_at_end():
            reasons.append(f"the walk ends with {sorted(end)} on, the demonstration with "
                           f"{sorted(demo.on_at_end())}")
    for stage in analysis.stages:
        for child, m in stage.margins.items():
            if m < margin:
                reasons.append(f"at stage {stage.index}, {child} has a margin of {m:.3f} "
                               f"stimulus units, below the floor {margin:g}")
    return analysis, reasons


def _solve(cost, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
           max_iterations: int) -> tuple[np.ndarray, dict]:
    from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver

    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(x0.size, "theta")
    prog.AddBoundingBoxConstraint(lower, upper, x)
    prog.AddCost(cost, vars=x)
    snopt = SnoptSolver()
    solver = snopt if snopt.available() and snopt.enabled() else IpoptSolver()
    if solver.solver_id() == SnoptSolver.id():
        prog.SetSolverOption(solver.solver_id(), "Major iterations limit", max_iterations)
        prog.SetSolverOption(solver.solver_id(), "Major optimality tolerance", 1e-5)
    else:
        prog.SetSolverOption(solver.solver_id(), "max_iter", max_iterations)
        prog.SetSolverOption(solver.solver_id(), "tol", 1e-6)
    result = solver.Solve(prog, np.clip(x0, lower, upper), None)
    theta = np.clip(result.GetSolution(x), lower, upper)
    info = {"solver": solver.solver_id().name(), "success": bool(result.is_success()),
            "status": str(result.get_solution_result()).split(".")[-1]}
    return theta, info


def learn_sequence(spec_entry: ActivationDynamicsParams, demo: Demonstration, *,
                   skill: str, margin: float = DEFAULT_MARGIN,
                   window: float = DEFAULT_WINDOW,
                   regularization: float = DEFAULT_REGULARIZATION,
                   max_iterations: int = 100, step: float = ROLLOUT_STEP) -> LearnedSequence:
    """Learns a sequence skill's W_i, W_g and tau from a demonstration (module docstring).

    Args:
        spec_entry: the skill's entry of the skill spec (its children, in neuron order, and
            neuron parameters h, w0, beta, ...; its own W_i and W_g are not used).
        demo: the demonstration (:func:`~drake_hds.learning.load_demonstration` with the
            entry's children).
        skill: the skill's name.
        margin: the certificate's margin floor, in stimulus units.
        window: the switching window of :func:`derive_relations` [s].
        regularization: the weight of the regulariser.
        max_iterations: the solver's iteration limit.
        step: the rollout's step [s].

    Raises:
        LearningRefusedError: when the demonstrated order cannot be compiled.
    """
    relations, base = initial_params(spec_entry, demo, window=window, margin=margin,
                                     skill=skill)
    demonstration, demo = demo, on_grid(demo, step)
    layout = _layout(base)
    theta0 = layout.vector(base)
    lower, upper = layout.bounds()
    scale = np.maximum(np.abs(theta0), 0.1)

    def cost(theta):
        theta = np.asarray(theta)
        activation = rollout(theta, layout, base, demo)
        residuals = _residuals(demo, activation)
        total = sum(r * r for r in residuals)
        change = (theta - theta0) / scale
        return total + regularization * sum(d * d for d in change)

    theta, info = _solve(cost, theta0, lower, upper, max_iterations=max_iterations)
    params = layout.params(base, theta)
    start = rollout(theta0, layout, base, demo)
    end = rollout(theta, layout, base, demo)
    t0, t1 = event_times(demo, start), event_times(demo, end)
    events = []
    for c in demo.children:
        e = demo.times[c]
        for kind, demonstrated in (("on", e.on), ("off", e.off)):
            learned, initial = t1[(c, kind)], t0[(c, kind)]
            if demonstrated is None and learned is None and initial is None:
                continue
            events.append(EventFit(c, kind, demonstrated,
                                   None if learned is None else _value(learned),
                                   None if initial is None else _value(initial)))
    analysis, reasons = certify(params, demo, skill=skill, margin=margin)
    for e in events:
        if e.demonstrated is not None and e.learned is None:
            reasons.append(f"{e.child} {e.event}: demonstrated at {e.demonstrated:.3f} s, it "
                           f"does not happen in the learned run")
        elif e.demonstrated is None and e.learned is not None:
            reasons.append(f"{e.child} {e.event}: not demonstrated, it happens at "
                           f"{e.learned:.3f} s in the learned run")
    return LearnedSequence(
        skill=skill, demonstration=demonstration, relations=tuple(relations), initial=base,
        params=params,
        parameters={name: (float(a), float(b), float(lo), float(hi)) for name, a, b, lo, hi
                    in zip(layout.names(list(demo.children)), theta0, theta, lower, upper,
                           strict=True)},
        events=tuple(events), cost=(float(cost(theta0)), float(cost(theta))), solver=info,
        analysis=analysis, margin=margin, refusals=tuple(reasons),
        rollouts={"initial": start, "learned": end, "grid": demo},
    )


__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_REGULARIZATION",
    "DEFAULT_WINDOW",
    "HORIZON_AFTER",
    "ROLLOUT_STEP",
    "EventFit",
    "LearnedSequence",
    "LearningRefusedError",
    "TAU_BOUNDS",
    "TIME_SCALE",
    "WEIGHT_BOUND",
    "certify",
    "derive_relations",
    "event_times",
    "goal_times",
    "initial_params",
    "learn_sequence",
    "on_grid",
    "rollout",
]
