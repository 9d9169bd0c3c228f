"""A behaviour-tree coordinator (py_trees): the baseline the activation dynamics are compared
against.

It drives the same movement primitives and the same controller as the activation dynamics
(ADs), through the same activation inputs; only the ADs are replaced. It is written the way a
behaviour-tree user would write a reactive grasp, in the postcondition-precondition-action
style, and reads the same signals the ADs read: each primitive's goal distance g,
responsibility r and prediction error p.

**The tree** (every composite memoryless, so every tick re-checks every condition from the
root)::

    Sequence  Grasp-Box
    ├── Condition  root active               (the root activation > 0.5)
    └── Selector  skills
        ├── Sequence  Frontal
        │   ├── Condition  most responsible   (see below)
        │   └── <stage chain of Frontal>
        ├── Sequence  Top ...
        └── Sequence  Slide-and-Grasp ...

A skill's stage chain is back-chained from its stages s_0 ... s_n, read from the spec's tree
file (:class:`TreeSpec`, ``diagrams/grasp_box.tree.yaml`` for Grasp Box):
the last stage's action, preceded by the achievement of the stage before it::

    chain(k) = Sequence(achieve(k - 1), Action(s_k))        chain(0) = Action(s_0)
    achieve(k) = Selector(Done(s_k), chain(k))

so Frontal reads::

    Sequence  Frontal: lift
    ├── Selector  Frontal: close done?
    │   ├── Condition  Fingers-Close g < 0.1 and p < 0.6 and Grasp g < 0.5
    │   └── Sequence  Frontal: close
    │       ├── Selector  Frontal: approach done?
    │       │   ├── Condition  Grasp g < 0.15
    │       │   └── Sequence  Frontal: approach
    │       │       ├── Selector  Frontal: reach done?
    │       │       │   ├── Condition  Pre-Grasp g < 0.2 and Fingers-Open g < 0.1
    │       │       │   └── Parallel  Frontal: reach   [Pre-Grasp, Fingers-Open]
    │       │       └── Parallel  Frontal: approach    [Grasp, Fingers-Open]
    │       └── Parallel  Frontal: close               [Grasp, Fingers-Close]
    └── Parallel  Frontal: lift                        [Fingers-Close, Lift]

- An action is a Parallel of one ``Activate`` leaf per primitive of its stage; each stays
  RUNNING for as long as it is ticked. So the primitives that must keep acting once their
  own stage is done are those of the next stage too: Fingers-Open holds the fingers open
  through the approach, Grasp holds the hand at the book while the fingers close, and
  Fingers-Close keeps squeezing through the lift (and Slide-and-Grasp's push) -- the same
  primitives the ADs keep on. The last stage never succeeds: the lifted book is held.
- A stage's postcondition ``Done`` is a threshold on its primitives' g
  (:attr:`BehaviourTreeConfig.reached`), and, for a grasp, Fingers-Close's p below
  :attr:`BehaviourTreeConfig.slip_prediction_error` (the force and, where the spec sets
  ``load_error_scale``, the held load it expects are there), debounced: a grasp is lost
  once p has stayed at or above it for :attr:`BehaviourTreeConfig.slip_time`, as a
  behaviour-tree user filters any noisy sensor condition. (While the hand drags a flat book
  over the table, the held load jumps, mostly for 4 to 60 ms at a time; a tree that reads
  p at every tick then gives up the push and restarts the grasp, again and again.) While
  the next stage runs (all its primitives were on at the previous tick), the looser
  :attr:`BehaviourTreeConfig.hold` threshold applies: the hand leaves the pre-grasp pose when
  it moves in to grasp, and a latched primitive (Slide-Push) no longer sees its goal once it
  is off; a hold above 1 keeps the stage done for as long as the next one runs. What a
  stage must keep rather than reach (Frontal's close keeps the hand at the grasp pose that
  the approach reached) is held to its ``hold`` threshold always.
- Re-entry: when a postcondition is lost, the tree falls back to the stage that restores it.
  When the book slips out of the lifted hand, Fingers-Close's force or held load drops (p
  jumps), or, for Frontal, the book slides in the squeezing hand (Grasp's g, the hand's
  pose relative to the book, rises above its hold), "close done?" fails, and the tree
  checks the earlier stages: with the hand still at the grasp pose it closes again;
  otherwise (the book fell away or slid) the hand is no longer at the grasp pose, so Frontal
  re-opens the fingers and reaches, approaches, closes and lifts again.

**Which skill.** The ADs let the most responsible skill win the competition. The Selector's
guard on each skill, ``most responsible``, does the same: a skill is eligible when its
responsibility (the minimum of its primitives' r, as the AD's) is at least
:attr:`BehaviourTreeConfig.responsibility_min` and it ranks first, the skill that ran at the
previous tick counting :attr:`BehaviourTreeConfig.responsibility_margin` more (hysteresis:
no switching back and forth where two responsibilities cross); ties go to the Selector's
order (the spec's). Top's constant 0.85 orientation responsibility is below Frontal's ~1 for
an upright book and below Slide-and-Grasp's ~1 for a flat one, and above the other's ~0,
so it is the fallback for both, and it takes over whenever neither specialist is
responsible (a book tipping over passes through it).

**The predicted cost.** With the scenario's predictor on, the tree reads the same C as the
ADs' competition (the look-ahead then runs a copy of this tree, see
:class:`~drake_hds.prediction.Predictor`). A tree cannot be inhibited by degrees, so it does
what a behaviour-tree user does with a failed precondition: a tick that sees C at or above
:attr:`BehaviourTreeConfig.predicted_cost_threshold` marks the skill that ran at the previous
tick *blocked*, and a blocked skill is not eligible (the Selector falls back to the next most
responsible) until the root activation goes off. So the skill stays blocked once the
look-ahead of the skill that took over no longer sees the cost, which, for Frontal blocked
by an obstacle and Top running, is at once: unblocked, Frontal would rank first again and
run into the obstacle once more. C is held between look-aheads, so after a block the tree
blocks no other skill for one predictor period (``predicted_cost_period``): until the
next look-ahead, which predicts the flow of the skill that took over, C is still the blocked
skill's.

**Activations.** Each tick gives a target 0 or 1 per (skill, child) pair (1: its
``Activate`` leaf was ticked). With ``blend_time: 0`` the activations switch to it; with
``blend_time > 0`` they ramp linearly towards it at 1 / blend_time per second. A primitive
shared by several skills (Fingers-Close) gets the probabilistic OR of its pairs, as from the
ADs. Skill activations (logged as ``<skill>.activation``) follow the Selector's choice the
same way.

**In Drake**, :class:`BehaviourTreeCoordinator` is a LeafSystem with a periodic discrete
update every ``tick_period`` that ticks the tree; its discrete state holds the activations
it outputs, the previous tick's targets (the tree's decisions) and the blocked skills, and
every output but the logged skill signals depends on that state alone, so it forms no
algebraic loop with the primitives, whose g, r, p it reads. The tree's leaves read only the
inputs and that state, so a tick is a function of the context (py_trees' own statuses do not
change a decision): a copy of the system given the same state and inputs decides the same,
which is what the predictor's look-ahead relies on.

Long because the tree file's schema, the tree and its LeafSystem are one baseline that
reads the same stage names and thresholds, and the docstring above, which draws the tree and
its decisions, is a seventh of the module; the coordinator is the only user of the tree.
"""


import dataclasses
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import py_trees
from py_trees.common import Status
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_hds._yaml import load_typed
from drake_hds.errors import InputError

#: The values of the scenario's ``coordinator`` key.
COORDINATORS: tuple[str, ...] = ("activation_dynamics", "behaviour_tree")


@dataclass(frozen=True)
class Stage:
    """One stage of a sequence skill's tree.

    Attributes:
        name: shown in the tree ("reach", "close", ...).
        act: the skill's children that its action activates (one ``Activate`` leaf each, in
            a Parallel).
        done: the children whose goal distance must be below its threshold for the stage's
            postcondition (empty for the last stage, which never ends).
        slip: the children whose prediction error must also be below
            ``slip_prediction_error``, or above it for less than ``slip_time`` (a grasp
            that holds).
        keep: the children whose goal distance must stay below its ``hold`` threshold,
            whichever stage runs: what an earlier stage reached and this one must not lose
            (the hand at the grasp pose while the fingers close), not a goal of this stage.
    """

    name: str
    act: tuple[str, ...]
    done: tuple[str, ...] = ()
    slip: tuple[str, ...] = ()
    keep: tuple[str, ...] = ()


@dataclass
class StageSpec:
    """A :class:`Stage` as a tree file writes it (lists where the Stage has tuples)."""

    name: str = ""
    act: list[str] = field(default_factory=list)
    done: list[str] = field(default_factory=list)
    slip: list[str] = field(default_factory=list)
    keep: list[str] = field(default_factory=list)

    def stage(self) -> Stage:
        return Stage(self.name, tuple(self.act), tuple(self.done), tuple(self.slip),
                     tuple(self.keep))


@dataclass
class TreeSpec:
    """A skill spec's behaviour-tree baseline, from its tree file
    (``<spec>.tree.yaml`` beside the spec, e.g. ``diagrams/grasp_box.tree.yaml``).

    Attributes:
        stages: sequence skill -> its stages, in order.
        reached: primitive -> the goal distance g below which its part of a stage is done.
        hold: primitive -> the looser g threshold that applies while the next stage runs
            (and always to a stage's ``keep``); a primitive without one uses ``reached``.
        source: the file it was loaded from (set by :func:`load_tree_spec`).
    """

    stages: dict[str, list[StageSpec]] = field(default_factory=dict)
    reached: dict[str, float] = field(default_factory=dict)
    hold: dict[str, float] = field(default_factory=dict)
    source: str = ""


def tree_file(spec) -> Path:
    """The tree file of a skill spec: ``<spec stem>.tree.yaml`` beside its file."""
    source = Path(spec.source or "skill_spec.yaml")
    return source.with_name(f"{source.stem}.tree.yaml")


def load_tree_spec(path: str | Path) -> TreeSpec:
    """Loads a tree file (:class:`TreeSpec`).

    Raises:
        InputError: the file is missing or not as documented, naming it and the key.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: coordinator behaviour_tree: expected the tree file of the "
                         f"skill spec here (stages, reached, hold), found none")
    tree = load_typed(TreeSpec, filename=path)
    if tree.source:
        raise InputError(f"{path}: source: unknown key (it is set by the loader)")
    for skill, stages in tree.stages.items():
        if not stages:
            raise InputError(f"{path}: stages.{skill}: expected at least one stage")
        for k, stage in enumerate(stages):
            if not stage.name or not stage.act:
                raise InputError(f"{path}: stages.{skill}[{k}]: expected a name and the "
                                 f"primitives it activates (act)")
    for key in ("reached", "hold"):
        for name, value in getattr(tree, key).items():
            if not value > 0:
                raise InputError(f"{path}: {key}.{name}: expected a goal distance > 0, got "
                                 f"{value!r}")
    return dataclasses.replace(tree, source=str(path))


@dataclass
class BehaviourTreeConfig:
    """Settings of the behaviour-tree coordinator (scenario key ``behaviour_tree``).

    Attributes:
        tick_period: the tree's tick period [s]; at most 0.02 (50 Hz); in a scenario, a
            whole number of plant steps.
        blend_time: 0: activations switch 0/1 at a tick; > 0: they ramp linearly between 0
            and 1 in this time [s] (at least one tick).
        responsibility_min: the responsibility a skill needs to be eligible.
        responsibility_margin: how much more responsible than the running skill another
            must be to take over.
        slip_prediction_error: a grasp holds while Fingers-Close's p is below this.
        slip_time: how long [s] p must have stayed at or above ``slip_prediction_error``, at
            consecutive ticks, before the grasp counts as lost (rounded to whole ticks); 0:
            at the first tick.
        reached: primitive -> the goal distance g below which its part of a stage is done:
            entries that replace those of the tree file (:class:`TreeSpec`) one by one.
        hold: primitive -> the looser g threshold that applies while the next stage runs,
            replacing the tree file's likewise.
        predicted_cost_threshold: a predicted cost C at or above this blocks the skill that
            runs (see the module's docstring).
    """

    tick_period: float = 0.02
    blend_time: float = 0.0
    responsibility_min: float = 0.5
    responsibility_margin: float = 0.1
    slip_prediction_error: float = 0.6
    slip_time: float = 0.1
    reached: dict[str, float] = field(default_factory=dict)
    hold: dict[str, float] = field(default_factory=dict)
    predicted_cost_threshold: float = 0.5

    def validate(self) -> None:
        """Raises ValueError naming the first field that is not as documented."""

        def fail(key: str, expected: str, got) -> None:
            raise ValueError(f"BehaviourTreeConfig.{key}: expected {expected}, got {got!r}")

        def number(value) -> bool:
            return (not isinstance(value, bool) and isinstance(value, (int, float))
                    and math.isfinite(value))

        if not number(self.tick_period) or not 0 < self.tick_period <= 0.02:
            fail("tick_period", "a period in (0, 0.02] s (at least 50 Hz)", self.tick_period)
        if not number(self.blend_time) or not (
            self.blend_time == 0 or self.blend_time >= self.tick_period
        ):
            fail("blend_time", f"0 (switch) or a time >= tick_period "
                 f"({self.tick_period:g} s)", self.blend_time)
        for key in ("responsibility_min", "slip_prediction_error", "predicted_cost_threshold"):
            value = getattr(self, key)
            if not number(value) or not 0 < value <= 1:
                fail(key, "a number in (0, 1]", value)
        if not number(self.slip_time) or self.slip_time < 0:
            fail("slip_time", "a time >= 0 s", self.slip_time)
        if not number(self.responsibility_margin) or not 0 <= self.responsibility_margin < 1:
            fail("responsibility_margin", "a number in [0, 1)", self.responsibility_margin)
        for key in ("reached", "hold"):
            for name, value in getattr(self, key).items():
                if not number(value) or value <= 0:
                    fail(f"{key}.{name}", "a goal distance > 0", value)


@dataclass(frozen=True)
class Decision:
    """What one tick decided.

    Attributes:
        targets: the (skill, child) pairs whose ``Activate`` leaf was ticked (target 1).
        skill: the skill the Selector ran, or None.
        stages: skill -> the names of the stages whose action ran, outermost last.
    """

    targets: frozenset[tuple[str, str]]
    skill: str | None
    stages: dict[str, tuple[str, ...]]

    def stage(self, skill: str) -> str | None:
        """The last (innermost-first: the deepest running) stage of ``skill``, or None."""
        names = self.stages.get(skill, ())
        return names[-1] if names else None


class _Inputs:
    """What the leaves read during a tick (one object per tree, not py_trees' global
    blackboard, so that several trees can live in one process)."""

    def __init__(self):
        self.g: dict[str, float] = {}
        self.r: dict[str, float] = {}
        self.p: dict[str, float] = {}
        self.root = 0.0
        self.running: frozenset[tuple[str, str]] = frozenset()
        self.previous_skill: str | None = None
        self.blocked: frozenset[str] = frozenset()
        self.slipping: frozenset[str] = frozenset()
        # Written by the leaves.
        self.targets: set[tuple[str, str]] = set()
        self.skill: str | None = None
        self.stages: dict[str, list[str]] = {}


class _Condition(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, test):
        super().__init__(name)
        self._test = test

    def update(self) -> Status:
        return Status.SUCCESS if self._test() else Status.FAILURE


class _Activate(py_trees.behaviour.Behaviour):
    """Keeps one (skill, child) activation on while it is ticked: always RUNNING."""

    def __init__(self, inputs: _Inputs, skill: str, child: str, stage: str):
        super().__init__(f"{skill}: activate {child}")
        self._inputs, self._pair, self._stage = inputs, (skill, child), stage

    def update(self) -> Status:
        self._inputs.targets.add(self._pair)
        stages = self._inputs.stages.setdefault(self._pair[0], [])
        if not stages or stages[-1] != self._stage:
            stages.append(self._stage)
        return Status.RUNNING


class BehaviourTree:
    """The py_trees tree of a skill spec and its tick on (g, r, p) values (no Drake).

    Args:
        spec: the skill spec; its root must be a competition over sequence skills whose
            stages ``tree`` gives.
        config: thresholds and margins (its ``reached`` and ``hold`` replace the tree's).
        tree: the stages and thresholds; default the spec's tree file (:func:`tree_file`).

    Raises:
        InputError: the tree file is missing or wrong, or the spec's skills, or the
            primitive names of the tree or the config, do not match the stages (one line).
    """

    def __init__(self, spec, config: BehaviourTreeConfig | None = None,
                 tree: TreeSpec | None = None):
        self.config = config if config is not None else BehaviourTreeConfig()
        self.config.validate()
        self.spec = spec
        tree = load_tree_spec(tree_file(spec)) if tree is None else tree
        stages = {skill: [s.stage() for s in items] for skill, items in tree.stages.items()}
        #: primitive -> its g thresholds, the tree's with the config's on top.
        self.reached = {**tree.reached, **self.config.reached}
        self.hold = {**tree.hold, **self.config.hold}
        root = spec.root
        where = tree.source or spec.source or "<skill spec>"
        self.skills: list[str] = list(spec.skills[root].children)
        for skill in self.skills:
            if skill not in spec.skills or skill not in stages:
                raise InputError(
                    f"{where}: coordinator behaviour_tree: expected the root {root!r} to have "
                    f"only skills with behaviour-tree stages ({sorted(stages)}), got {skill!r}"
                )
            children = spec.skills[skill].children
            for stage in stages[skill]:
                for name in (*stage.act, *stage.done, *stage.slip, *stage.keep):
                    if name not in children or name not in spec.primitives:
                        raise InputError(
                            f"{where}: coordinator behaviour_tree: stage {stage.name!r} of "
                            f"{skill!r} names {name!r}, which is not a primitive child of it"
                        )
        for key in ("reached", "hold"):
            for source, table in ((where, getattr(tree, key)),
                                  ("behaviour_tree", getattr(self.config, key))):
                for name in table:
                    if name not in spec.primitives:
                        raise InputError(
                            f"{source}: {key}: expected primitives of the skill spec, got "
                            f"{name!r}"
                        )
        self.stages = {skill: tuple(stages[skill]) for skill in self.skills}
        #: Every (skill, child) pair the tree can activate, in the spec's order.
        self.pairs: list[tuple[str, str]] = [
            (skill, child) for skill in self.skills for child in spec.skills[skill].children
        ]
        self._inputs = _Inputs()
        self.root = self._build()

    # ---------------------------------------------------------------- the tree
    def _threshold(self, skill: str, k: int, name: str) -> float:
        """The g threshold of ``name`` in stage k's postcondition: ``hold`` while stage
        k + 1 runs, else ``reached``."""
        inputs = self._inputs
        following = self.stages[skill][k + 1]
        running = all((skill, c) in inputs.running for c in following.act)
        return self._lookup(self.hold if running else self.reached, name)

    def _lookup(self, table: Mapping[str, float], name: str) -> float:
        if name in table:
            return table[name]
        if name in self.reached:
            return self.reached[name]
        raise InputError(f"behaviour_tree.reached: expected a threshold for {name!r}")

    def _done(self, skill: str, k: int) -> bool:
        stage, inputs = self.stages[skill][k], self._inputs
        return (
            all(inputs.g[n] < self._threshold(skill, k, n) for n in stage.done)
            and all(inputs.g[n] < self._lookup(self.hold, n) for n in stage.keep)
            and all(n not in inputs.slipping for n in stage.slip)
        )

    def _chain(self, skill: str, k: int):
        stage = self.stages[skill][k]
        action = py_trees.composites.Parallel(
            f"{skill}: {stage.name}",
            policy=py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False),
            children=[_Activate(self._inputs, skill, c, stage.name) for c in stage.act],
        )
        if k == 0:
            return action
        return py_trees.composites.Sequence(
            f"{skill}: {stage.name} (after {self.stages[skill][k - 1].name})", memory=False,
            children=[self._achieve(skill, k - 1), action],
        )

    def _achieve(self, skill: str, k: int):
        stage = self.stages[skill][k]
        return py_trees.composites.Selector(
            f"{skill}: {stage.name} done?", memory=False, children=[
                _Condition(f"{skill}: {stage.name} done",
                           lambda skill=skill, k=k: self._done(skill, k)),
                self._chain(skill, k),
            ],
        )

    def responsibility(self, skill: str) -> float:
        """A sequence skill's responsibility: the minimum of its children's r."""
        return min(self._inputs.r[c] for c in self.spec.skills[skill].children)

    def _most_responsible(self) -> str | None:
        config, inputs = self.config, self._inputs
        best, best_score = None, -math.inf
        for skill in self.skills:
            r = self.responsibility(skill)
            if r < config.responsibility_min or skill in inputs.blocked:
                continue
            score = r + (config.responsibility_margin if skill == inputs.previous_skill else 0)
            if score > best_score:
                best, best_score = skill, score
        return best

    def _select(self, skill: str) -> bool:
        if self._most_responsible() != skill:
            return False
        self._inputs.skill = skill
        return True

    def _build(self):
        spec = self.spec
        branches = []
        for skill in self.skills:
            n = len(self.stages[skill])
            branches.append(py_trees.composites.Sequence(skill, memory=False, children=[
                _Condition(f"{skill}: most responsible",
                           lambda skill=skill: self._select(skill)),
                self._chain(skill, n - 1),
            ]))
        return py_trees.composites.Sequence(spec.root, memory=False, children=[
            _Condition(f"{spec.root}: active", lambda: self._inputs.root > 0.5),
            py_trees.composites.Selector(f"{spec.root}: skills", memory=False,
                                         children=branches),
        ])

    def ascii(self) -> str:
        """The tree as text (py_trees' display)."""
        return py_trees.display.unicode_tree(self.root)

    # ---------------------------------------------------------------- ticking
    def tick(
        self,
        signals: Mapping[str, Sequence[float]],
        *,
        root: float = 1.0,
        running: Sequence[tuple[str, str]] = (),
        previous_skill: str | None = None,
        blocked: Collection[str] = (),
        slipping: Collection[str] | None = None,
    ) -> Decision:
        """Ticks the tree once.

        Args:
            signals: primitive -> its (g, r, p).
            root: the root activation.
            running: the pairs that were targeted at the previous tick (the stages that run).
            previous_skill: the skill the Selector ran at the previous tick, or None.
            blocked: the skills that a predicted cost blocked (not eligible).
            slipping: the primitives whose grasp counts as lost (their p has stayed at or
                above ``slip_prediction_error`` for ``slip_time``); default: those whose
                p is at or above it now.
        """
        inputs = self._inputs
        inputs.g = {n: float(s[0]) for n, s in signals.items()}
        inputs.r = {n: float(s[1]) for n, s in signals.items()}
        inputs.p = {n: float(s[2]) for n, s in signals.items()}
        inputs.root = float(root)
        inputs.running = frozenset(running)
        inputs.previous_skill = previous_skill
        inputs.blocked = frozenset(blocked)
        if slipping is None:
            slipping = [n for n, p in inputs.p.items() if p >= self.config.slip_prediction_error]
        inputs.slipping = frozenset(slipping)
        inputs.targets, inputs.skill, inputs.stages = set(), None, {}
        self.root.tick_once()
        return Decision(
            targets=frozenset(inputs.targets), skill=inputs.skill,
            stages={k: tuple(v) for k, v in inputs.stages.items()},
        )


def blend(current: np.ndarray, target: np.ndarray, *, tick_period: float,
          blend_time: float) -> np.ndarray:
    """The activations one tick later: ``target`` (blend_time 0) or a linear ramp towards it
    at 1 / blend_time per second."""
    if blend_time <= 0:
        return np.asarray(target, dtype=float).copy()
    step = tick_period / blend_time
    return np.asarray(current, dtype=float) + np.clip(target - current, -step, step)


class BehaviourTreeCoordinator(LeafSystem):
    """The tree as a Drake system: a periodic discrete update ticks it.

    .. pydrake_system::

        name: BehaviourTreeCoordinator
        input_ports:
        - <primitive>.signals (one per primitive)
        - root_activation
        - predicted_cost
        output_ports:
        - <skill>/<child> (one per pair)
        - <skill>.activation
        - <skill>.child_activation
        - <skill>.signals
        - state

    ``<primitive>.signals`` (3): each primitive's (g, r, p), its ``signals`` output.
    ``predicted_cost`` (1): the predictor's C (optional: unconnected, C = 0).
    Discrete state: [a (M pairs); targets (M); skill a (S); skill targets (S); root (1);
    blocked (S); no block before this time (1); for each primitive, the consecutive ticks
    its p has been at or above ``slip_prediction_error`` (P)], updated every
    ``tick_period`` from t = 0;
    ``state`` outputs it (the predictor copies it into its own tree).
    ``predicted_cost_period``: the predictor's period [s] (see the module's docstring).
    Every output but ``<skill>.signals`` (for logging: what the skill's parent would see, as
    the ADs compute it) depends on the discrete state only. ``<root>.child_activation`` is
    the skill activations.
    """

    def __init__(self, spec, primitives: Sequence[str],
                 config: BehaviourTreeConfig | None = None,
                 tree: TreeSpec | None = None,
                 predicted_cost_period: float = 0.0):
        super().__init__()
        if not math.isfinite(predicted_cost_period) or predicted_cost_period < 0:
            raise ValueError(
                f"BehaviourTreeCoordinator.predicted_cost_period: expected a period >= 0 s, "
                f"got {predicted_cost_period!r}"
            )
        self.predicted_cost_period = float(predicted_cost_period)
        self.tree = BehaviourTree(spec, config, tree)
        self.config = self.tree.config
        self.primitives = list(primitives)
        tree = self.tree
        M, S, P = len(tree.pairs), len(tree.skills), len(self.primitives)
        self._M, self._S = M, S
        self._blocked = slice(2 * M + 2 * S + 1, 2 * M + 3 * S + 1)
        self._not_before = 2 * M + 3 * S + 1
        self._slip_ticks = slice(2 * M + 3 * S + 2, 2 * M + 3 * S + 2 + P)
        size = 2 * M + 3 * S + 2 + P
        # The ticks at which p must have been at or above its threshold, the present one
        # included, for a grasp to count as lost.
        self._slip_ticks_needed = 1 + round(self.config.slip_time / self.config.tick_period)
        self._signals = [self.DeclareVectorInputPort(f"{name}.signals", 3)
                         for name in self.primitives]
        self._root = self.DeclareVectorInputPort("root_activation", 1)
        self._cost = self.DeclareVectorInputPort("predicted_cost", 1)
        self._xd = self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(self.config.tick_period, 0.0, self._tick)
        state = {self.xd_ticket()}
        self._pair_index = {pair: i for i, pair in enumerate(tree.pairs)}
        for i, (skill, child) in enumerate(tree.pairs):
            self.DeclareVectorOutputPort(
                f"{skill}/{child}", 1,
                lambda context, output, i=i: output.SetAtIndex(
                    0, context.get_discrete_state(self._xd).GetAtIndex(i)),
                prerequisites_of_calc=state,
            )
        root = spec.root
        for name in [root, *tree.skills]:
            self.DeclareVectorOutputPort(
                f"{name}.activation", 1,
                lambda context, output, name=name: output.SetFromVector(
                    [self._skill_activation(context, name)]),
                prerequisites_of_calc=state,
            )
            n = len(spec.skills[name].children)
            self.DeclareVectorOutputPort(
                f"{name}.child_activation", n,
                lambda context, output, name=name: output.SetFromVector(
                    self._child_activations(context, name)),
                prerequisites_of_calc=state,
            )
            self.DeclareVectorOutputPort(
                f"{name}.signals", 3,
                lambda context, output, name=name: output.SetFromVector(
                    self._skill_signals(context, name)),
                prerequisites_of_calc={self.xd_ticket()} | {p.ticket() for p in self._signals},
            )
        self.DeclareVectorOutputPort(
            "state", size,
            lambda context, output: output.SetFromVector(self._state(context)),
            prerequisites_of_calc=state,
        )

    def get_primitive_signals_input_port(self, primitive: str):
        """The (g, r, p) input of the primitive named ``primitive``."""
        return self._signals[self.primitives.index(primitive)]

    def get_root_activation_input_port(self):
        return self._root

    def get_predicted_cost_input_port(self):
        return self._cost

    def get_state_output_port(self):
        return self.GetOutputPort("state")

    def blocked_skills(self, context) -> list[str]:
        """The skills that a predicted cost has blocked."""
        x = self._state(context)[self._blocked]
        return [s for s, b in zip(self.tree.skills, x, strict=True) if b > 0.5]

    def get_pair_output_port(self, skill: str, child: str):
        return self.GetOutputPort(f"{skill}/{child}")

    # ---------------------------------------------------------------- state
    def _state(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).get_value()

    def _skill_activation(self, context, name: str) -> float:
        x = self._state(context)
        if name == self.tree.spec.root:
            return float(x[2 * self._M + 2 * self._S])
        return float(x[2 * self._M + self.tree.skills.index(name)])

    def _child_activations(self, context, name: str) -> np.ndarray:
        if name == self.tree.spec.root:
            x = self._state(context)
            return x[2 * self._M : 2 * self._M + self._S].copy()
        x = self._state(context)
        return np.array([x[self._pair_index[(name, c)]]
                         for c in self.tree.spec.skills[name].children])

    def _signal_table(self, context) -> dict[str, np.ndarray]:
        return {name: port.Eval(context) for name, port in zip(self.primitives, self._signals,
                                                               strict=True)}

    def _skill_signals(self, context, name: str) -> np.ndarray:
        """(g, r, p) of a skill as the ADs' outputs define them: a sequence's g is its last
        child's, r the minimum, p the maximum of activation x p; the root's g is the
        activation-weighted mean of its skills', r their maximum."""
        table = self._signal_table(context)
        spec = self.tree.spec

        def sequence(skill: str) -> np.ndarray:
            children = spec.skills[skill].children
            a = self._child_activations(context, skill)
            grp = np.array([table[c] for c in children])
            return np.array([grp[-1, 0], grp[:, 1].min(), (a * grp[:, 2]).max()])

        if name != spec.root:
            return sequence(name)
        grp = np.array([sequence(s) for s in self.tree.skills])
        o = self._child_activations(context, name)
        return np.array([(o @ grp[:, 0]) / (o.sum() + 1e-12), grp[:, 1].max(),
                         (o * grp[:, 2]).max()])

    def _tick(self, context, discrete_state) -> EventStatus:
        tree, config, M, S = self.tree, self.config, self._M, self._S
        x = self._state(context)
        a, targets = x[:M], x[M : 2 * M]
        skill_a, skill_targets = x[2 * M : 2 * M + S], x[2 * M + S : 2 * M + 2 * S]
        blocked, not_before = x[self._blocked].copy(), x[self._not_before]
        running = [pair for pair, t in zip(tree.pairs, targets, strict=True) if t > 0.5]
        previous = (tree.skills[int(np.argmax(skill_targets))]
                    if S and skill_targets.max() > 0.5 else None)
        root = float(self._root.Eval(context)[0])
        cost = float(self._cost.Eval(context)[0]) if self._cost.HasValue(context) else 0.0
        t = context.get_time()
        if root <= 0.5:
            blocked[:] = 0.0
        elif (previous is not None and cost >= config.predicted_cost_threshold
              and t >= not_before - 1e-9):
            blocked[tree.skills.index(previous)] = 1.0
            not_before = t + self.predicted_cost_period
        signals = self._signal_table(context)
        above = np.array([signals[n][2] >= config.slip_prediction_error
                          for n in self.primitives])
        slip_ticks = np.where(above, x[self._slip_ticks] + 1.0, 0.0)
        decision = tree.tick(
            signals, root=root, running=running, previous_skill=previous,
            blocked=[s for s, b in zip(tree.skills, blocked, strict=True) if b > 0.5],
            slipping=[n for n, k in zip(self.primitives, slip_ticks, strict=True)
                      if k >= self._slip_ticks_needed - 0.5],
        )
        new_targets = np.array([1.0 if pair in decision.targets else 0.0
                                for pair in tree.pairs])
        new_skill_targets = np.array([1.0 if s == decision.skill else 0.0
                                      for s in tree.skills])
        kwargs = dict(tick_period=config.tick_period, blend_time=config.blend_time)
        discrete_state.get_mutable_vector(self._xd).SetFromVector(np.concatenate([
            blend(a, new_targets, **kwargs), new_targets,
            blend(skill_a, new_skill_targets, **kwargs), new_skill_targets, [root], blocked,
            [not_before], slip_ticks,
        ]))
        return EventStatus.Succeeded()


__all__ = [
    "COORDINATORS",
    "StageSpec",
    "TreeSpec",
    "load_tree_spec",
    "tree_file",
    "BehaviourTree",
    "BehaviourTreeConfig",
    "BehaviourTreeCoordinator",
    "Decision",
    "Stage",
    "blend",
]
