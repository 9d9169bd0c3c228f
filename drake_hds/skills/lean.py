"""The skill hierarchy as one named sub-Diagram whose per-step path runs in C++.

:func:`BuildSkillHierarchyDiagram` builds the same hierarchy as
:func:`~drake_hds.skills.builder.add_skill_hierarchy` (same spec, same equations, same
controller law), in a form that costs a fraction per step:

- every movement primitive and every activation dynamics is still its own LeafSystem with
  continuous state: a ``SymbolicVectorSystem`` built by evaluating the Python systems' own
  equations on ``Expression`` (:meth:`MovementPrimitive.SymbolicEquations` of each of a
  primitive's parts, which share its activation;
  :func:`~drake_hds.neural.ActivationDynamicsAsExpressions`), so its derivatives and outputs
  are evaluated in C++;
- one :class:`~drake_hds.primitives.task_coordinates.TaskKinematics` evaluates every task
  coordinate and the controller's J and Jdot v once per plant state;
- what the Python hierarchy does in helper systems is folded into the systems that need it:
  a primitive combines its parents' activations (probabilistic OR) and its parts' g, r, p
  (max, min, max) in its own expressions;
- a skill with ``gate_children`` gives its children a_AD f(u_i) from a stateless
  ``"<skill>.gated"`` system that evaluates the AD's own ``gated_child_activation``
  expression on its activation sources and its state-only outputs (the AD's outputs stay
  state-only);
- the controller is :class:`~drake_hds.control.MergedTaskSpaceInverseDynamics`, which reads
  four ports and merges the rows of tasks on one coordinate; optionally it is sampled by a
  zero-order hold (``controller_period``, like the real WAM's 500 Hz loop).

The Python systems stay the reference: for tests, AutoDiff, ``Linearize`` and the fixed-point
analysis. ``tests/test_lean_hierarchy.py`` checks that both give the same activations.

**Ports of the sub-Diagram** (named ``"skill_hierarchy"``):

- inputs ``plant_state`` (the plant's [q; v]), ``contact_results`` (the plant's contact
  results, for the grasp-force sensors), ``root_activation`` (1) and ``predicted_cost``
  (one C per activation dynamics, in :attr:`SkillHierarchyDiagram.skills` order);
- output ``actuation`` (the plant's actuation input), and ``acceleration``: the controlled
  joints' desired accelerations (arm joints, then the actuated hand joints) from which the
  controller computes it, for a kinematic model of the robot (the predictor's);
- for logging: ``<name>.activation`` (1) and ``<name>.signals`` (3: g, r, p as its parents
  see them) for every primitive and skill, and per skill ``<skill>.child_activation``,
  ``<skill>.potential``, ``<skill>.cost_inhibition`` (N each), ``<skill>.stimulus`` (N) and
  ``<skill>.stimulus_terms`` (6 N, term-major). Outputs that nothing reads cost nothing;
- ``state``: every MP and AD state (with a behaviour-tree coordinator: every MP state and
  then the tree's discrete state), in the order of :meth:`SkillHierarchyDiagram.StateLayout`.

**The state vector.** :meth:`SkillHierarchyDiagram.GetStateVector` and
:meth:`SkillHierarchyDiagram.SetStateVector` read and write those states in a root context;
it is the ``state`` output's vector. (The sub-Diagram's continuous state also holds one
constant per stateless helper system, see ``_stateless``, which they leave alone.) A copy of
the hierarchy (the predictor's) restores the live one's state through them. A fresh context
holds zeros (a
``SymbolicVectorSystem`` has no default state of its own):
:meth:`SkillHierarchyDiagram.InitializeState` sets what the Python systems' initialisation
events would (MPs: y_hat = y; ADs: u = h, c = 0), from the plant state in the context.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.symbolic import Expression, Variable
from pydrake.symbolic import max as symbolic_max
from pydrake.symbolic import min as symbolic_min
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, OutputPort, ValueProducer
from pydrake.systems.primitives import (
    Demultiplexer,
    Multiplexer,
    SymbolicVectorSystem,
    ZeroOrderHold,
)

from drake_hds.control import MergedTaskSpaceInverseDynamics, TaskSpaceControllerConfig
from drake_hds.coordination.behaviour_tree import (
    COORDINATORS,
    BehaviourTreeConfig,
    BehaviourTreeCoordinator,
)
from drake_hds.errors import InputError
from drake_hds.neural import ActivationDynamics, ActivationDynamicsAsExpressions
from drake_hds.primitives import FingersClosePrimitive, MovementPrimitive
from drake_hds.primitives.movement_primitive import activation_or
from drake_hds.primitives.task_coordinates import TaskKinematics
from drake_hds.robot import RobotScene
from drake_hds.skills.builder import (
    _add_grasp_force_sensors,
    _named_bodies,
    _situation_system,
    controller_config_of,
    hand_couplings,
    make_coordinate,
    make_primitive,
    part_name,
)
from drake_hds.skills.spec import SkillSpec, validate_skill_spec

#: Names of the three signals a child reports to its parents, in port order.
SIGNALS = ("goal_distance", "responsibility", "prediction_error")


def combine_part_signals(parts: Sequence[Sequence]) -> tuple:
    """(g, r, p) of a primitive from its parts' (g, r, p): g = max (at its goal when every
    part is), r = min (responsible only where every part is), p = max. Works on floats and
    on Expressions."""
    if len(parts) == 1:
        return tuple(parts[0])
    if isinstance(parts[0][0], (Expression, Variable)):
        g, r, p = (x if isinstance(x, Expression) else Expression(x) for x in parts[0])
        for gk, rk, pk in parts[1:]:
            g, r, p = symbolic_max(g, gk), symbolic_min(r, rk), symbolic_max(p, pk)
        return g, r, p
    return (max(x[0] for x in parts), min(x[1] for x in parts), max(x[2] for x in parts))


@dataclass
class StateBlock:
    """Where one system's state sits in the hierarchy's state vector."""

    name: str
    kind: str  # "primitive", "activation_dynamics" or "behaviour_tree" (discrete state)
    start: int
    size: int


@dataclass
class SkillHierarchyDiagram:
    """What :func:`BuildSkillHierarchyDiagram` built.

    Attributes:
        diagram: the sub-Diagram (add it to a builder, then wire its ports by name).
        spec: the spec it was built from.
        scene: the robot scene whose plant it controls.
        skills: the skill names, in the order of the ``predicted_cost`` input.
        primitives: primitive name -> its part names (the tasks of the controller).
        names: every primitive and skill that has ``<name>.activation`` / ``.signals``
            outputs.
        mp_systems: primitive name -> its SymbolicVectorSystem (all its parts).
        ad_systems: skill name -> its SymbolicVectorSystem.
        reference_primitives: part name -> the Python MP whose equations it runs (not in
            the diagram; for InitializeState and tests).
        kinematics: the TaskKinematics system.
        controller: the controller system.
        coordinator: ``"activation_dynamics"`` or ``"behaviour_tree"``.
        tree: the :class:`~drake_hds.coordination.BehaviourTreeCoordinator` (coordinator
            ``"behaviour_tree"``; then ``ad_systems`` is empty), else None.
    """

    diagram: Diagram
    spec: SkillSpec
    scene: RobotScene
    skills: list[str]
    primitives: dict[str, list[str]]
    names: list[str]
    mp_systems: dict[str, SymbolicVectorSystem]
    ad_systems: dict[str, SymbolicVectorSystem]
    reference_primitives: dict[str, MovementPrimitive]
    kinematics: TaskKinematics
    controller: MergedTaskSpaceInverseDynamics
    blocks: list[StateBlock] = field(default_factory=list)
    coordinator: str = "activation_dynamics"
    tree: BehaviourTreeCoordinator | None = None
    _task_state_index: dict[str, int] = field(default_factory=dict)
    _grasp_sensors: dict[str, object] = field(default_factory=dict)
    _ad_initial: dict[str, np.ndarray] = field(default_factory=dict)
    _index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    _parts: dict[str, list[tuple[str, int]]] = field(default_factory=dict)

    def StateLayout(self) -> list[StateBlock]:
        """The blocks of the state vector: one per MP part and per AD, in vector order."""
        return list(self.blocks)

    @property
    def num_states(self) -> int:
        return sum(b.size for b in self.blocks)

    def _own_context(self, root_context):
        return self.diagram.GetMyContextFromRoot(root_context)

    def GetStateVector(self, root_context) -> np.ndarray:
        """Every MP and AD state (and the tree's), in :meth:`StateLayout` order (a copy)."""
        x = self._own_context(root_context).get_continuous_state_vector().CopyToVector()
        if self.tree is None:
            return x[self._index]
        xd = self.tree.GetMyContextFromRoot(root_context).get_discrete_state_vector()
        return np.concatenate([x[self._index], xd.CopyToVector()])

    def SetStateVector(self, root_context, x: Sequence[float]) -> None:
        """Sets every MP and AD state from a vector in :meth:`StateLayout` order.

        Raises:
            ValueError: x has the wrong size or is not finite.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.num_states,) or not np.isfinite(x).all():
            raise ValueError(
                f"SkillHierarchyDiagram.SetStateVector: expected {self.num_states} finite "
                f"numbers, got shape {x.shape}"
            )
        context = self.diagram.GetMyMutableContextFromRoot(root_context)
        x_all = context.get_continuous_state_vector().CopyToVector()
        n = self._index.size
        x_all[self._index] = x[:n]
        context.SetContinuousState(x_all)
        if self.tree is not None:
            self.tree.GetMyMutableContextFromRoot(root_context).SetDiscreteState(x[n:])

    def InitializeState(self, root_context) -> None:
        """Sets the state that the Python systems' initialisation events would: each MP's
        from its task coordinate (and its grasp force) in the context, each AD at rest."""
        states = self.kinematics.get_task_states_output_port().Eval(
            self.kinematics.GetMyContextFromRoot(root_context)
        )
        x = np.zeros(self.num_states)
        for block in self.blocks:
            if block.kind == "behaviour_tree":
                continue  # at rest: no activation, nothing blocked
            if block.kind == "activation_dynamics":
                x[block.start : block.start + block.size] = self._ad_initial[block.name]
                continue
            start = block.start
            for pname, size in self._parts[block.name]:
                mp = self.reference_primitives[pname]
                k = self._task_state_index[pname]
                y = states[self.kinematics.task_state_slice(k)][: mp.num_y]
                extra = {}
                if pname in self._grasp_sensors:
                    sensor = self._grasp_sensors[pname]
                    sensor_context = sensor.GetMyContextFromRoot(root_context)
                    extra = {sensed: sensor.GetOutputPort(sensed).Eval(sensor_context)
                             for sensed in mp.extra_input_names()}
                x[start : start + size] = mp.InitialState(y, extra)
                start += size
        self.SetStateVector(root_context, x)


class _ActivationDynamicsProbe(LeafSystem):
    """The logged signals of one activation dynamics (its activation, potential, cost
    inhibition and stimulus terms), from the Python :class:`ActivationDynamics` evaluated on
    the state and inputs of its SymbolicVectorSystem.

    .. pydrake_system::

        name: _ActivationDynamicsProbe
        input_ports:
        - ad_input
        - ad_output
        output_ports:
        - activation
        - child_activation
        - potential
        - cost_inhibition
        - stimulus
        - stimulus_terms

    ``ad_input`` is the AD system's input vector ([parents' activations; per child its
    (g, r, p); C]), ``ad_output`` its output ([f(u); u; c]). Nothing in the control loop
    reads this system, so it runs only when a logger does.
    """

    def __init__(self, params, num_parents: int):
        super().__init__()
        self._system = ActivationDynamics(params)
        self._scratch = self._system.CreateDefaultContext()
        self._num_parents = num_parents
        n = self._system.num_neurons
        self._n = n
        self._input = self.DeclareVectorInputPort("ad_input", num_parents + 3 * n + 1)
        self._output = self.DeclareVectorInputPort("ad_output", 3 * n)
        cache = self.DeclareCacheEntry(
            description="the Python AD's outputs",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make({}), calc=self._calc_all),
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )
        for name, size in (("activation", 1), ("child_activation", n), ("potential", n),
                           ("cost_inhibition", n), ("stimulus", n), ("stimulus_terms", 6 * n)):
            self.DeclareVectorOutputPort(
                name, size,
                lambda context, output, name=name: output.SetFromVector(
                    cache.Eval(context)[name]),
                prerequisites_of_calc={cache.ticket()},
            )

    def _calc_all(self, context, abstract_value) -> None:
        u = self._input.Eval(context)
        o = self._output.Eval(context)
        n, P = self._n, self._num_parents
        a = float(activation_or(list(u[:P])))
        grp = u[P : P + 3 * n].reshape(n, 3)
        system, scratch = self._system, self._scratch
        scratch.SetContinuousState(o[n:])
        system.get_activation_input_port().FixValue(scratch, [a])
        system.get_child_goal_distance_input_port().FixValue(scratch, grp[:, 0])
        system.get_child_responsibility_input_port().FixValue(scratch, grp[:, 1])
        system.get_child_prediction_error_input_port().FixValue(scratch, grp[:, 2])
        system.get_predicted_cost_input_port().FixValue(scratch, [u[-1]])
        values = {"activation": np.array([a])}
        for name in ("child_activation", "potential", "cost_inhibition", "stimulus",
                     "stimulus_terms"):
            values[name] = system.GetOutputPort(name).Eval(scratch).copy()
        abstract_value.set_value(values)


def _mux(builder: DiagramBuilder, name: str, sources: Sequence[OutputPort]):
    mux = builder.AddNamedSystem(name, Multiplexer([p.size() for p in sources]))
    for i, port in enumerate(sources):
        builder.Connect(port, mux.get_input_port(i))
    return mux


def _demux(builder: DiagramBuilder, name: str, source: OutputPort, sizes: Sequence[int]):
    demux = builder.AddNamedSystem(name, Demultiplexer(list(sizes)))
    builder.Connect(source, demux.get_input_port(0))
    return demux


def _stateless(name: str, inputs: np.ndarray, outputs: np.ndarray) -> SymbolicVectorSystem:
    """A SymbolicVectorSystem that only maps its input to its output.

    It carries one constant state (d/dt z = 0): a Diagram with continuous state asks every
    subsystem for its derivatives, and a SymbolicVectorSystem without state refuses. The
    state is not part of the hierarchy's state vector.
    """
    z = Variable(f"{name}.z")
    return SymbolicVectorSystem(
        state=np.array([z]), input=inputs, dynamics=np.array([Expression(0.0)]),
        output=outputs,
    )


def _variables(name: str, size: int) -> np.ndarray:
    return np.array([Variable(f"{name}[{i}]") for i in range(size)], dtype=object)


def BuildSkillHierarchyDiagram(
    spec: SkillSpec,
    scene: RobotScene,
    *,
    controller_config: TaskSpaceControllerConfig | None = None,
    controller_period: float = 0.0,
    logging_outputs: bool = True,
    name: str = "skill_hierarchy",
    coordinator: str = "activation_dynamics",
    behaviour_tree: BehaviourTreeConfig | None = None,
    predicted_cost_period: float = 0.0,
) -> SkillHierarchyDiagram:
    """Builds the hierarchy of ``spec`` for ``scene``'s plant as one sub-Diagram.

    Args:
        spec: the skill spec.
        scene: the robot scene (its plant is finalized; it is not part of the sub-Diagram).
        controller_config: the controller's gains (the spec's task gains are added).
        controller_period: 0 for a controller evaluated whenever the plant needs actuation;
            > 0 for one sampled by a zero-order hold with this period (s).
        logging_outputs: whether to add the ``<name>.activation``, ``.signals`` and the
            per-skill potential and stimulus outputs. Unread outputs are never evaluated,
            but their systems still take part in every cache invalidation of the loop, so a
            run that logs nothing (a benchmark, a look-ahead) leaves them out.
        coordinator: ``"activation_dynamics"`` (the paper's); ``"behaviour_tree"``: a
            :class:`~drake_hds.coordination.BehaviourTreeCoordinator` in place of every AD,
            which reads every MP's (g, r, p) and the root activation and drives the MPs'
            activation inputs where the ADs' outputs did. Its skills log
            ``<skill>.activation``, ``.child_activation`` and ``.signals`` (no potential,
            stimulus or cost inhibition); the tree reads the root's entry of
            ``predicted_cost``, and the ``state`` output and state vector hold the MP states
            and then the tree's discrete state.
        behaviour_tree: the tree's settings (coordinator ``"behaviour_tree"``).
        predicted_cost_period: the period of the predictor that feeds ``predicted_cost``
            [s], for the tree (see :class:`~drake_hds.coordination.BehaviourTreeCoordinator`).

    Raises:
        InputError: the spec is invalid, or names a frame, body or joint the scene lacks.
        ValueError: a controller config or period that is not valid.
    """
    validate_skill_spec(spec)
    if coordinator not in COORDINATORS:
        raise ValueError(
            f"BuildSkillHierarchyDiagram.coordinator: expected one of {list(COORDINATORS)}, "
            f"got {coordinator!r}"
        )
    use_tree = coordinator == "behaviour_tree"
    if not np.isfinite(controller_period) or controller_period < 0:
        raise ValueError(
            f"BuildSkillHierarchyDiagram.controller_period: expected a period >= 0 s, got "
            f"{controller_period!r}"
        )
    where = spec.source or "<skill spec>"
    plant = scene.plant
    builder = DiagramBuilder()

    skills = list(spec.skills)

    # Task coordinates: one TaskKinematics for every part.
    parts: list[tuple[str, str, int, object]] = []  # (mp name, part name, k, part)
    coordinates = []
    for mp_name, mp_spec in spec.primitives.items():
        for k, part in enumerate(mp_spec.parts):
            pname = part_name(mp_name, mp_spec, part)
            coordinates.append(
                make_coordinate(scene, pname, part, f"{where}: primitives.{mp_name}.parts[{k}]")
            )
            parts.append((mp_name, pname, k, part))
    kinematics = builder.AddSystem(TaskKinematics(plant, coordinates))
    task_states = _demux(
        builder, "task_states", kinematics.get_task_states_output_port(),
        kinematics.task_state_sizes,
    )

    situation_bodies, grasped = _named_bodies(spec, plant)
    situation = builder.AddSystem(_situation_system(spec, plant, situation_bodies))
    sensors = _add_grasp_force_sensors(builder, scene, grasped)

    # Who activates whom.
    parents_of: dict[str, list[tuple[str, int]]] = {}
    for skill_name, entry in spec.skills.items():
        for i, child in enumerate(entry.children):
            parents_of.setdefault(child, []).append((skill_name, i))

    # Activation dynamics first (the primitives read their outputs); their inputs are
    # connected once every child's signal ports exist. Per AD: its SVS, a demux of its
    # child activations into scalars, and a stateless SVS of the same equations that gives
    # the signals its parent sees.
    ad_out: dict[str, tuple] = {}
    ad_systems: dict[str, SymbolicVectorSystem] = {}
    ad_initial: dict[str, np.ndarray] = {}
    ad_inputs: dict[str, tuple] = {}
    # Per skill, where its children read their activations: its child_activation, or
    # a_AD f(u_i) for a skill with gate_children.
    to_children: dict[str, Demultiplexer] = {}
    gated_systems: dict[str, SymbolicVectorSystem] = {}
    tree = None
    if use_tree:
        tree = builder.AddNamedSystem("behaviour_tree", BehaviourTreeCoordinator(
            spec, list(spec.primitives), behaviour_tree,
            predicted_cost_period=predicted_cost_period))
    for skill_name, entry in spec.skills.items() if not use_tree else ():
        n = len(entry.children)
        parents = parents_of.get(skill_name, [])
        num_a = max(1, len(parents))
        # One (g, r, p) per child: a primitive combines its parts itself.
        a_vars = _variables(f"{skill_name}.a", num_a)
        child = [_variables(f"{skill_name}.child[{i}]", 3) for i in range(n)]
        c_var = Variable(f"{skill_name}.C")
        exprs = ActivationDynamicsAsExpressions(
            entry,
            activation=activation_or(list(a_vars)),
            child_goal_distance=[c[0] for c in child],
            child_responsibility=[c[1] for c in child],
            child_prediction_error=[c[2] for c in child],
            predicted_cost=c_var,
            name=skill_name,
        )
        inputs = np.concatenate([a_vars, *child, [c_var]])
        outputs = np.concatenate([
            exprs.outputs["child_activation"], exprs.outputs["potential"],
            exprs.outputs["cost_inhibition"],
        ])
        ad = builder.AddNamedSystem(skill_name, SymbolicVectorSystem(
            state=exprs.state, input=inputs, dynamics=exprs.derivatives, output=outputs,
        ))
        ad_systems[skill_name] = ad
        ad_initial[skill_name] = np.concatenate([np.full(n, entry.h), np.zeros(n)])
        o_vars = _variables(f"{skill_name}.o", 3 * n)
        state_subs = {exprs.state[i]: o_vars[n + i] for i in range(2 * n)}
        signals = builder.AddNamedSystem(f"{skill_name}.signals", _stateless(
            f"{skill_name}.signals",
            np.concatenate([o_vars, *child]),
            np.array([exprs.outputs[s][0].Substitute(state_subs) for s in SIGNALS]),
        ))
        split = _demux(builder, f"{skill_name}.child_activations", ad.get_output_port(),
                       [1] * n + [n, n])
        ad_out[skill_name] = (split, signals)
        to_children[skill_name] = split
        if entry.gate_children:
            # a_AD f(u_i), from the AD's own activation sources and its state-only outputs.
            gated = builder.AddNamedSystem(f"{skill_name}.gated", _stateless(
                f"{skill_name}.gated", np.concatenate([a_vars, o_vars]),
                np.array([e.Substitute(state_subs)
                          for e in exprs.outputs["gated_child_activation"]]),
            ))
            gated_systems[skill_name] = gated
            to_children[skill_name] = _demux(
                builder, f"{skill_name}.gated_child_activations", gated.get_output_port(),
                [1] * n)
        ad_inputs[skill_name] = (num_a, parents)

    # Primitives: one SVS per primitive, whose parts (one task coordinate each) share its
    # activation; it reports the primitive's g, r, p (combined over the parts).
    mp_systems: dict[str, SymbolicVectorSystem] = {}
    reference: dict[str, MovementPrimitive] = {}
    mp_out: dict[str, tuple] = {}
    mp_parts: dict[str, list[tuple[str, int]]] = {}
    task_state_index: dict[str, int] = {}
    grasp_sensor_of: dict[str, object] = {}
    commands, weights, tasks = [], [], []
    by_primitive: dict[str, list] = {}
    for (mp_name, pname, k, part), coordinate in zip(parts, coordinates, strict=True):
        by_primitive.setdefault(mp_name, []).append((pname, k, part, coordinate))
    for mp_name, members in by_primitive.items():
        parents = parents_of.get(mp_name, [])
        a_vars = _variables(f"{mp_name}.activation", max(1, len(parents)))
        a = activation_or([Expression(v) for v in a_vars])
        if use_tree:
            for skill, _ in parents:
                if skill not in tree.tree.skills:
                    raise InputError(
                        f"{where}: coordinator behaviour_tree: primitive {mp_name!r} has the "
                        f"parent {skill!r}, which is not a skill of the tree"
                    )
            sources = [tree.get_pair_output_port(skill, mp_name) for skill, _ in parents]
        else:
            sources = [to_children[skill].get_output_port(i) for skill, i in parents]
        inputs, states, dynamics, part_commands, signals = list(a_vars), [], [], [], []
        mp_parts[mp_name] = []
        for pname, k, part, coordinate in members:
            mp = make_primitive(pname, part)
            reference[pname] = mp
            equations = mp.SymbolicEquations(a)
            index = kinematics.coordinate_index(pname)
            task_state_index[pname] = index
            sources.append(task_states.get_output_port(index))
            if mp.get_situation_input_port() is not None:
                body = situation_bodies[(mp_name, k)]
                port = situation.get_signal_output_port(body, part.situation.signal)
                if port.size() != mp.get_situation_input_port().size():
                    raise InputError(
                        f"{where}: primitives.{mp_name}.parts[{k}].primitive.responsibility: "
                        f"expected a model of dimension {port.size()} (the size of the "
                        f"situation's {part.situation.signal}), got "
                        f"{mp.get_situation_input_port().size()}"
                    )
                sources.append(port)
            if isinstance(mp, FingersClosePrimitive):
                sensor = sensors[int(grasped[(mp_name, k)].index())]
                grasp_sensor_of[pname] = sensor
                sources += [sensor.GetOutputPort(sensed) for sensed in mp.extra_input_names()]
            inputs += [v for _, part_vars in equations.inputs for v in part_vars]
            states += equations.state
            dynamics += equations.dynamics
            part_commands.append(equations.task_command)
            signals.append((equations.goal_distance, equations.responsibility,
                            equations.prediction_error))
            mp_parts[mp_name].append((pname, len(equations.state)))
            tasks.append(coordinate)
        outputs = [
            *[e for command in part_commands for e in command],
            a,
            *combine_part_signals(signals),
            *[Expression(v) for v in states],
        ]
        system = builder.AddNamedSystem(mp_name, SymbolicVectorSystem(
            state=np.array(states), input=np.array(inputs), dynamics=np.array(dynamics),
            output=np.array(outputs),
        ))
        mp_systems[mp_name] = system
        mux = _mux(builder, f"{mp_name}.inputs", sources)
        builder.Connect(mux.get_output_port(0), system.get_input_port())
        K = len(members)
        out = _demux(builder, f"{mp_name}.outputs", system.get_output_port(),
                     [len(c) for c in part_commands] + [1, 3, len(states)])
        mp_out[mp_name] = (out, K)
        commands += [out.get_output_port(j) for j in range(K)]
        weights += [out.get_output_port(K)] * K

    # Each child's (g, r, p) as its parents see them: a primitive's from its system, a
    # skill's from its signals system.
    def child_signal_ports(child: str) -> list[OutputPort]:
        if child in spec.primitives:
            out, K = mp_out[child]
            return [out.get_output_port(K + 1)]
        return [ad_out[child][1].get_output_port()]

    predicted_cost = builder.AddNamedSystem(
        "predicted_cost", Demultiplexer([1] * len(skills))
    )
    root_pass = builder.AddNamedSystem("root_activation", Demultiplexer([1]))
    ad_input_mux = {}
    if use_tree:
        builder.Connect(
            _mux(builder, "primitive_signals",
                 [mp_out[m][0].get_output_port(mp_out[m][1] + 1) for m in spec.primitives]
                 ).get_output_port(0),
            tree.get_primitive_signals_input_port(),
        )
        builder.Connect(root_pass.get_output_port(0), tree.get_root_activation_input_port())
        builder.Connect(predicted_cost.get_output_port(skills.index(spec.root)),
                        tree.get_predicted_cost_input_port())
    for skill_name, entry in spec.skills.items() if not use_tree else ():
        split, signals = ad_out[skill_name]
        num_a, parents = ad_inputs[skill_name]
        activation_sources = (
            [to_children[s].get_output_port(i) for s, i in parents] if parents
            else [root_pass.get_output_port(0)]
        )
        grp_sources = [p for c in entry.children for p in child_signal_ports(c)]
        cost = predicted_cost.get_output_port(skills.index(skill_name))
        mux = _mux(builder, f"{skill_name}.inputs", [*activation_sources, *grp_sources, cost])
        builder.Connect(mux.get_output_port(0), ad_systems[skill_name].get_input_port())
        ad_input_mux[skill_name] = mux
        if skill_name in gated_systems:
            builder.Connect(
                _mux(builder, f"{skill_name}.gated.inputs",
                     [*activation_sources, ad_systems[skill_name].get_output_port()]
                     ).get_output_port(0),
                gated_systems[skill_name].get_input_port())
        signals_mux = _mux(builder, f"{skill_name}.signals.inputs",
                           [ad_systems[skill_name].get_output_port(), *grp_sources])
        builder.Connect(signals_mux.get_output_port(0), signals.get_input_port())

    # The controller.
    config = controller_config_of(spec, controller_config)
    controller = builder.AddNamedSystem("task_space_controller", MergedTaskSpaceInverseDynamics(
        plant, kinematics=kinematics, arm_joints=scene.arm_joints,
        hand_joints=scene.hand_actuated_joints, couplings=hand_couplings(scene), tasks=tasks,
        config=config,
    ))
    builder.Connect(kinematics.get_jacobians_output_port(),
                    controller.get_task_jacobians_input_port())
    builder.Connect(_mux(builder, "task_commands", commands).get_output_port(0),
                    controller.get_task_commands_input_port())
    builder.Connect(_mux(builder, "task_activations", weights).get_output_port(0),
                    controller.get_task_activations_input_port())
    actuation = controller.get_actuation_output_port()
    if controller_period > 0:
        hold = builder.AddNamedSystem(
            "controller_hold", ZeroOrderHold(controller_period, actuation.size())
        )
        builder.Connect(actuation, hold.get_input_port())
        actuation = hold.get_output_port()

    # Exported ports.
    builder.ExportInput(kinematics.get_plant_state_input_port(), "plant_state")
    builder.ConnectInput("plant_state", situation.get_plant_state_input_port())
    builder.ConnectInput("plant_state", controller.get_plant_state_input_port())
    for i, sensor in enumerate(sensors.values()):
        if i == 0:
            builder.ExportInput(sensor.get_contact_results_input_port(), "contact_results")
        else:
            builder.ConnectInput("contact_results", sensor.get_contact_results_input_port())
    builder.ExportInput(root_pass.get_input_port(0), "root_activation")
    builder.ExportInput(predicted_cost.get_input_port(0), "predicted_cost")
    builder.ExportOutput(actuation, "actuation")
    builder.ExportOutput(controller.get_acceleration_output_port(), "acceleration")

    # Outputs for logging, from Python systems that nothing in the loop reads: they are
    # evaluated only where (and when) a logger reads them.
    names = [*spec.primitives, *skills] if logging_outputs else []
    if use_tree and logging_outputs:
        names = [*spec.primitives, spec.root, *tree.tree.skills]
        for skill_name in names[len(spec.primitives):]:
            for port_name in ("activation", "child_activation", "signals"):
                builder.ExportOutput(tree.GetOutputPort(f"{skill_name}.{port_name}"),
                                     f"{skill_name}.{port_name}")
    for mp_name in spec.primitives if logging_outputs else ():
        out, K = mp_out[mp_name]
        builder.ExportOutput(out.get_output_port(K), f"{mp_name}.activation")
        builder.ExportOutput(out.get_output_port(K + 1), f"{mp_name}.signals")
    for skill_name, entry in spec.skills.items() if logging_outputs and not use_tree else ():
        split, signals = ad_out[skill_name]
        num_a, _ = ad_inputs[skill_name]
        probe = builder.AddNamedSystem(
            f"{skill_name}.probe", _ActivationDynamicsProbe(entry, num_a)
        )
        builder.Connect(ad_input_mux[skill_name].get_output_port(0),
                        probe.get_input_port(0))
        builder.Connect(ad_systems[skill_name].get_output_port(), probe.get_input_port(1))
        for port_name in ("activation", "child_activation", "potential", "cost_inhibition",
                          "stimulus", "stimulus_terms"):
            builder.ExportOutput(probe.GetOutputPort(port_name), f"{skill_name}.{port_name}")
        builder.ExportOutput(signals.get_output_port(), f"{skill_name}.signals")

    # The state vector: every MP and AD state, ADs first, then the MP parts, then (with a
    # tree) the tree's discrete state; the ``state`` output stacks the same pieces.
    blocks, start, pieces = [], 0, []
    for skill_name, ad in ad_systems.items():
        size = ad.num_continuous_states()
        blocks.append(StateBlock(skill_name, "activation_dynamics", start, size))
        n = size // 2
        pieces += [ad_out[skill_name][0].get_output_port(n),
                   ad_out[skill_name][0].get_output_port(n + 1)]
        start += size
    for mp_name, system in mp_systems.items():
        size = system.num_continuous_states()
        blocks.append(StateBlock(mp_name, "primitive", start, size))
        out, K = mp_out[mp_name]
        pieces.append(out.get_output_port(K + 2))
        start += size
    if use_tree:
        size = tree.get_state_output_port().size()
        blocks.append(StateBlock(tree.get_name(), "behaviour_tree", start, size))
        pieces.append(tree.get_state_output_port())
    builder.ExportOutput(_mux(builder, "state", pieces).get_output_port(0), "state")
    diagram = builder.Build()
    diagram.set_name(name)
    # Where each block sits in the sub-Diagram's continuous state, which holds its systems'
    # states in the order the systems were added (and the stateless systems' constants).
    offset, offsets = 0, {}
    for system in diagram.GetSystems():
        offsets[system.get_name()] = offset
        offset += system.num_continuous_states()
    index = np.concatenate(
        [np.arange(offsets[b.name], offsets[b.name] + b.size) for b in blocks
         if b.kind != "behaviour_tree"]
    ).astype(int)
    return SkillHierarchyDiagram(
        diagram=diagram, spec=spec, scene=scene, skills=skills,
        primitives={
            mp_name: [part_name(mp_name, s, p) for p in s.parts]
            for mp_name, s in spec.primitives.items()
        },
        names=names, mp_systems=mp_systems, ad_systems=ad_systems,
        reference_primitives=reference, kinematics=kinematics, controller=controller,
        blocks=blocks, coordinator=coordinator, tree=tree, _task_state_index=task_state_index,
        _grasp_sensors=grasp_sensor_of,
        _ad_initial=ad_initial, _index=index, _parts=mp_parts,
    )


__all__ = [
    "SIGNALS",
    "SkillHierarchyDiagram",
    "StateBlock",
    "BuildSkillHierarchyDiagram",
    "combine_part_signals",
]
