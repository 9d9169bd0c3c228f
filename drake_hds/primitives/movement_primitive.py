"""The movement-primitive system: the extended MP interface of paper Section II.

An MP is a dynamical system on task coordinates, ydot_des = f(y, p_DS) (Eq. 1), extended by an
activation input a and three signals in [0, 1] for the activation dynamics: goal distance g,
responsibility r and prediction error p. :class:`MovementPrimitive` is one LeafSystem with one
or more *parts* (a position and an orientation attractor that one neuron activates, say), each
a law of :mod:`drake_hds.primitives.laws` on its own task coordinate; the single-part factories
(:func:`LinearAttractorPrimitive`, :func:`OrientationAttractorPrimitive`, :func:`DmpPrimitive`,
:func:`FingersOpenPrimitive`, :func:`FingersClosePrimitive`) build one from a config.

Long because :func:`MovementPrimitive_` is one scalar-type template (``TemplateSystem``)
of about 510 lines: its ports, its one cache entry for the command and g, r, p, and its
scalar conversion must stay in one class body; the rest are its thin factories.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import (
    BasicVector_,
    ContinuousStateIndex,
    DiagramBuilder,
    LeafSystem_,
    OutputPort,
)
from pydrake.systems.primitives import Multiplexer
from pydrake.systems.scalar_conversion import TemplateSystem

import drake_hds.primitives.kernels as kernels
from drake_hds import kernel as km
from drake_hds.errors import SimulationDivergedError
from drake_hds.instrument import callback
from drake_hds.interface import (
    ActivationInput,
    ActivationInputs,
    check_activation_inputs,
    state_vector,
)
from drake_hds.primitives.config import (
    DmpConfig,
    FingersConfig,
    LinearAttractorConfig,
    OrientationAttractorConfig,
)
from drake_hds.primitives.laws import (
    DmpLaw,
    FingersCloseLaw,
    LinearAttractorLaw,
    OrientationAttractorLaw,
    PartLaw,
    pack,
)

#: The signals a discrete primitive reports before its first update: not at its goal,
#: responsible, no prediction error.
NEUTRAL_SIGNALS = (1.0, 1.0, 0.0)


@dataclass(frozen=True)
class InputLayout:
    """Where each part reads its block of a vector input: the input has ``size`` elements and
    part k's block starts at ``starts[k]`` (-1: the part reads nothing of it).

    The hierarchy gives every primitive the whole vector of its task kinematics (every task
    coordinate's [y; ydot]) and of its situation system, and each part reads its own block:
    no Demultiplexer sits between them.
    """

    size: int
    starts: tuple[int, ...]


def _default_layout(sizes: Sequence[int]) -> InputLayout:
    starts, offset = [], 0
    for size in sizes:
        starts.append(offset if size else -1)
        offset += size
    return InputLayout(size=offset, starts=tuple(starts))


def _check_layout(where: str, layout: InputLayout, sizes: Sequence[int]) -> InputLayout:
    if not isinstance(layout, InputLayout) or len(layout.starts) != len(sizes):
        raise ValueError(f"{where}: expected an InputLayout with one start per part, "
                         f"got {layout!r}")
    for k, (start, size) in enumerate(zip(layout.starts, sizes, strict=True)):
        if size and not (0 <= start and start + size <= layout.size):
            raise ValueError(f"{where}.starts[{k}]: part {k} reads {size} elements, which do "
                             f"not fit at {start} in an input of size {layout.size}")
    return layout


@TemplateSystem.define("MovementPrimitive_")
def MovementPrimitive_(T):
    class Impl(LeafSystem_[T]):
        """A movement primitive of one or more parts (paper Section II, Eq. 1).

        .. pydrake_system::

            name: MovementPrimitive
            input_ports:
            - activation (one per parent, see ActivationInput)
            - task_state
            - next_task_state (optional, discrete state only)
            - situation (only if a part's responsibility reads it)
            - grasp (only with a Fingers Close part)
            output_ports:
            - command
            - signals
            - task_command
            - command_weight
            - goal_distance
            - responsibility
            - prediction_error
            - y_hat
            - state

        Ports (part k has a coordinate y_k of size n_k and rate ydot_k of size m_k):

        - ``activation``: a in [0, 1], the probabilistic OR of the parents' activations
          (:func:`~drake_hds.interface.activation_or`; each clipped to [0, 1]), each read as
          its :class:`~drake_hds.interface.ActivationInput` says (by default one input of
          size 1).
        - ``task_state``: [y_k; ydot_k] of each part, each at the start its
          :class:`InputLayout` gives (by default the parts' blocks one after the other).
        - ``next_task_state`` (discrete state only; optional): the task state with each ydot
          the rate at which y moves over the coming step (a TaskKinematics'
          ``next_task_states``), laid out as ``task_state``. The update reads it where it is
          connected, so that y_hat moves with y as a semi-implicit discrete plant will move
          it; unconnected, the update uses ``task_state``'s ydot.
        - ``situation``: the vector that a part's responsibility model reads (the object's
          position in the world, say), laid out likewise.
        - ``grasp`` (2): [F, L], the grasping force and the held load (a
          :class:`~drake_hds.primitives.GraspForceSensor`), for a Fingers Close part.
        - ``command`` (sum_k m_k + 1): [ydot_des_k of each part; a]: the desired task
          velocities of Eq. 1 (not scaled by a) and the activation, the diagonal entry of
          W_y in Eq. 2 for the part's task. What the controller reads.
        - ``signals`` (3): (g, r, p) as the parents see them: g = max over the parts (at its
          goal when every part is), r = min (responsible only where every part is), p = max
          (any part off its prediction). What the parents read.
        - ``task_command``, ``command_weight``, ``goal_distance``, ``responsibility``,
          ``prediction_error``: the same values one by one; ``y_hat`` every part's prediction,
          ``state`` the whole state [y_hat_k; DS state_k of each part].

        ``signals`` depends on the state, the task state, the situation and the grasp, never
        on the activation, so an MP and its activation dynamics form no algebraic loop.
        ``command`` depends on the task state (a DMP's: not), the state where a part's command
        reads it (latched goals, DMPs), the goals and the activation.

        **Prediction** (every part), the continuous-time form of the paper's
        y_hat = y + dt ydot: y_hat follows what the MP expects the coordinate to do, corrected
        towards the observation with time constant T_p (``prediction.time_constant``)::

            d(y_hat)/dt = a ydot_des + (1 - a) ydot + (y - y_hat) / T_p
            p           = min(1, |y - y_hat| / error_scale)   (+ part terms, e.g. force)

        The error e = y - y_hat obeys de/dt = (ydot - v_exp) - e / T_p with v_exp = a ydot_des
        + (1 - a) ydot. So (i) in steady motion e = T_p (ydot - v_exp), the paper's
        dt (ydot_observed - ydot_commanded) with T_p in the place of dt: an active MP whose
        command is not followed (the object is pushed, the hand is blocked) sees p grow;
        (ii) a jump of y that ydot does not explain (the object is displaced) makes e jump by
        the displacement at once and decay as exp(-t / T_p); (iii) an inactive MP expects
        nothing of its own, so only such unexplained jumps raise its p.

        **Time.** With ``time_step`` 0 the state is continuous and its derivatives are the
        parts' equations. With ``time_step`` h > 0 it is discrete and advances by one
        exponential-Euler step of h at every multiple of h (:mod:`drake_hds.primitives.kernels`:
        each linear decay exact, the rest explicit). The update computes the step's
        ``command`` and ``signals`` from the state and inputs it reads, as the continuous
        outputs would, and holds them, with the next state, in two more groups of discrete
        state that the output ports show until the next update: one callback per step and
        none per output, and the plant, the controller and the ADs read outputs one step
        (1 ms with the plant) old, as from a sampled sensor. Either way an initialisation
        event sets y_hat = y and each part's DS state from the task state (and the grasp),
        so that p starts at 0, and the held outputs at that state; a look-ahead that copies
        states in suppresses it and calls :meth:`UpdateHeldOutputs` instead.

        **Goals** are one numeric parameter: every part's goal y* one after the other
        (:meth:`SetGoal`, :meth:`GetGoal`).
        """

        def _construct(self, parts: Sequence[PartLaw], *, name: str = "movement_primitive",
                       parents: Sequence[ActivationInput] | None = None,
                       task_state: InputLayout | None = None,
                       situation: InputLayout | None = None,
                       time_step: float = 0.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            parts = list(parts)
            if not parts or not all(isinstance(p, PartLaw) for p in parts):
                raise ValueError(f"MovementPrimitive '{name}': parts: expected at least one "
                                 f"part law, got {parts!r}")
            self.set_name(name)
            self._construct_args = dict(parts=parts, name=name, parents=parents,
                                        task_state=task_state, situation=situation,
                                        time_step=time_step)
            if isinstance(time_step, bool) or not isinstance(time_step, (int, float)) or not (
                    math.isfinite(time_step) and time_step >= 0):
                raise ValueError(f"MovementPrimitive '{name}': time_step: expected a step "
                                 f">= 0 s (0: continuous), got {time_step!r}")
            self._time_step = float(time_step)
            self._parts = parts
            self._is_float = T is float
            self._parents = check_activation_inputs(
                f"MovementPrimitive '{name}'.parents",
                parents if parents is not None else [ActivationInput()])
            task_sizes = [p.num_y + p.num_ydot for p in parts]
            self._task_layout = _check_layout(
                f"MovementPrimitive '{name}'.task_state",
                task_state if task_state is not None else _default_layout(task_sizes),
                task_sizes)
            situation_sizes = [p.responsibility.size if p.responsibility.source == "situation"
                               else 0 for p in parts]
            self._situation_layout = None
            if any(situation_sizes):
                self._situation_layout = _check_layout(
                    f"MovementPrimitive '{name}'.situation",
                    situation if situation is not None else _default_layout(situation_sizes),
                    situation_sizes)
            packed = pack(parts, self._task_layout.starts,
                          self._situation_layout.starts if self._situation_layout is not None
                          else [-1] * len(parts))
            self._ints = packed.ints
            self._data = packed.data if self._is_float else packed.data.astype(object)
            self._update_kernel = km.for_scalar(kernels.primitive_update, T)
            self._command_kernel = km.for_scalar(kernels.primitive_command, T)
            self._signals_kernel = km.for_scalar(kernels.primitive_signals, T)
            self._advance_kernel = km.for_scalar(kernels.primitive_advance, T)
            self._scratch = km.scalar_array(T, kernels.SCRATCH)
            self._empty = km.scalar_array(T, 0)

            # Per part: slices of the task state (y, ydot), the situation (or None) and the
            # state; of the command (m) and the goals (n).
            self._slices = []
            state_start = command_start = goal_start = 0
            for k, part in enumerate(parts):
                t0 = self._task_layout.starts[k]
                s_size = situation_sizes[k]
                s0 = self._situation_layout.starts[k] if s_size else -1
                self._slices.append((
                    slice(t0, t0 + part.num_y), slice(t0 + part.num_y, t0 + task_sizes[k]),
                    slice(s0, s0 + s_size) if s_size else None,
                    slice(state_start, state_start + part.num_states),
                    slice(command_start, command_start + part.num_ydot),
                    slice(goal_start, goal_start + part.num_y),
                ))
                state_start += part.num_states
                command_start += part.num_ydot
                goal_start += part.num_y
            self._num_states = state_start
            self._num_commands = command_start
            self._reads_grasp = any(p.reads_grasp for p in parts)

            # Inputs.
            self._activations = ActivationInputs(self, self._parents, is_float=self._is_float)
            self._activation_ports = self._activations.ports
            self._task_state = self.DeclareVectorInputPort("task_state", self._task_layout.size)
            self._next_task_state = (
                self.DeclareVectorInputPort("next_task_state", self._task_layout.size)
                if self._time_step > 0 else None)
            self._situation = (
                self.DeclareVectorInputPort("situation", self._situation_layout.size)
                if self._situation_layout is not None else None)
            self._grasp = self.DeclareVectorInputPort("grasp", 2) if self._reads_grasp else None

            # Parameters and state.
            goals = np.concatenate([p.goal for p in parts])
            self._goal_index = self.DeclareNumericParameter(BasicVector_[T](goals))
            initial = np.zeros(self._num_states)
            self._command_reads_y = any(p.command_reads_y for p in parts)
            self._command_reads_state = any(p.command_reads_state for p in parts)
            self._advance_reads_goal = any(p.advance_reads_goal for p in parts)
            m = self._num_commands

            def output(port_name, size, calc, prerequisites):
                return self.DeclareVectorOutputPort(
                    port_name, size, callback(self, port_name, calc),
                    prerequisites_of_calc=prerequisites)

            if self._time_step > 0:
                # The state and this step's outputs, each a group that an output port shows.
                self._state_index = self.DeclareDiscreteState(BasicVector_[T](initial))
                self._command_index = self.DeclareDiscreteState(BasicVector_[T](np.zeros(m + 1)))
                self._signals_index = self.DeclareDiscreteState(
                    BasicVector_[T](np.array(NEUTRAL_SIGNALS)))
                self.DeclarePeriodicDiscreteUpdateEvent(
                    period_sec=self._time_step, offset_sec=0.0,
                    update=callback(self, "update", self._update))
                self.DeclareInitializationDiscreteUpdateEvent(
                    update=callback(self, "initialize", self._initialize_discrete))
                state = self.xd_ticket()
                self._command = self.DeclareStateOutputPort("command", self._command_index)
                self._signals = self.DeclareStateOutputPort("signals", self._signals_index)
                self._state_port = self.DeclareStateOutputPort("state", self._state_index)
                on_command = on_signals = {state}
                self._task_command = output("task_command", m, lambda c, out: out.SetFromVector(
                    self._command.Eval(c)[:m]), on_command)
                self._command_weight = output(
                    "command_weight", 1, lambda c, out: out.SetFromVector(
                        self._command.Eval(c)[m:]), on_command)
            else:
                self._state_index = None
                self.DeclareContinuousState(BasicVector_[T](initial))
                self._calc_derivatives = callback(self, "derivatives", self._derivatives)
                self.DeclareInitializationUnrestrictedUpdateEvent(
                    update=callback(self, "initialize", self._initialize_continuous))
                state = self.xc_ticket()
                # Outputs with the dependencies that each really has.
                task = self._task_state.ticket()
                params = self.all_parameters_ticket()
                activation = {port.ticket() for port in self._activation_ports}
                command_prereqs = {params}
                if self._command_reads_y:
                    command_prereqs.add(task)
                if self._command_reads_state:
                    command_prereqs.add(state)
                signal_prereqs = {state, task, params}
                if self._situation is not None:
                    signal_prereqs.add(self._situation.ticket())
                if self._grasp is not None:
                    signal_prereqs.add(self._grasp.ticket())
                self._command = output("command", m + 1, self._calc_command,
                                       command_prereqs | activation)
                self._signals = output("signals", 3, self._calc_signals, signal_prereqs)
                on_signals = {self._signals.cache_entry().ticket()}
                self._task_command = output("task_command", m, self._calc_task_command,
                                            command_prereqs)
                self._command_weight = output(
                    "command_weight", 1, lambda c, out: out.SetFromVector(
                        [self._activation(c)]), activation)
                self._state_port = self.DeclareStateOutputPort(
                    "state", ContinuousStateIndex(0))
            self._signal_ports = [
                output(kind, 1, lambda c, out, i=i: out.SetFromVector(
                    self._signals.Eval(c)[i : i + 1]), on_signals)
                for i, kind in enumerate(("goal_distance", "responsibility", "prediction_error"))
            ]
            y_hat = np.concatenate([np.arange(s[3].start, s[3].start + p.num_y)
                                    for s, p in zip(self._slices, parts, strict=True)])
            self._y_hat = output("y_hat", len(y_hat), lambda c, out: out.SetFromVector(
                self._state(c)[y_hat]), {state})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, **other._construct_args, converter=converter)

        # --- accessors ------------------------------------------------------------------

        @property
        def parts(self) -> list[PartLaw]:
            return list(self._parts)

        @property
        def num_y(self) -> int:
            """n of the first part (of the only one, for a single-part primitive)."""
            return self._parts[0].num_y

        @property
        def num_ydot(self) -> int:
            return self._parts[0].num_ydot

        @property
        def num_commands(self) -> int:
            """sum_k m_k, the size of ``task_command``."""
            return self._num_commands

        @property
        def time_step(self) -> float:
            return self._time_step

        @property
        def parents(self) -> tuple[ActivationInput, ...]:
            return self._parents

        def get_activation_input_port(self, k: int = 0):
            """The k-th parent's activation input (the only one, by default)."""
            return self._activation_ports[k]

        def get_task_state_input_port(self):
            return self._task_state

        def get_next_task_state_input_port(self):
            """The ``next_task_state`` input (discrete state only, else None)."""
            return self._next_task_state

        def get_situation_input_port(self):
            """The ``situation`` input, or None if no part's responsibility reads one."""
            return self._situation

        def get_grasp_input_port(self):
            """The ``grasp`` input [F, L], or None without a Fingers Close part."""
            return self._grasp

        def get_command_output_port(self):
            return self._command

        def get_signals_output_port(self):
            return self._signals

        def get_task_command_output_port(self):
            return self._task_command

        def get_command_weight_output_port(self):
            return self._command_weight

        def get_goal_distance_output_port(self):
            return self._signal_ports[0]

        def get_responsibility_output_port(self):
            return self._signal_ports[1]

        def get_prediction_error_output_port(self):
            return self._signal_ports[2]

        def get_y_hat_output_port(self):
            return self._y_hat

        def get_state_output_port(self):
            return self._state_port

        # --- context helpers -------------------------------------------------------------

        def GetGoal(self, context, part: int = 0) -> np.ndarray:
            """y* of a part in this context."""
            return context.get_numeric_parameter(self._goal_index).CopyToVector()[
                self._slices[part][5]]

        def SetGoal(self, context, goal: Sequence[float], part: int = 0) -> None:
            """Sets y* of a part in this context (for instance a new goal for a DMP)."""
            n = self._parts[part].num_y
            goal = np.asarray(goal, dtype=float)
            if goal.shape != (n,) or not np.all(np.isfinite(goal)):
                raise ValueError(
                    f"{self.get_name()}: goal: expected {n} finite numbers, got {goal!r}")
            value = context.get_mutable_numeric_parameter(self._goal_index)
            goals = value.CopyToVector()
            goals[self._slices[part][5]] = goal
            value.SetFromVector(goals)

        def InitialState(self, task_state: Sequence[float],
                         grasp: Sequence[float] | None = None) -> np.ndarray:
            """The state that initialisation sets for the ``task_state`` input's value (and
            the ``grasp`` [F, L] of a Fingers Close part): each part's [y_hat = y; its DS
            state's initial value]."""
            task_state = np.asarray(task_state, dtype=float)
            if task_state.shape != (self._task_layout.size,):
                raise ValueError(
                    f"{self.get_name()}: InitialState: task_state: expected "
                    f"{self._task_layout.size} numbers, got shape {task_state.shape}")
            x = []
            for part, (y, _, _, _, _, _) in zip(self._parts, self._slices, strict=True):
                x += list(task_state[y]) + part.initial_ds(task_state[y], grasp)
            return np.array(x)

        def SetStateVector(self, context, x) -> None:
            """Sets the state (this system's own context). With a time step the held
            outputs stay as they are until the next update or :meth:`UpdateHeldOutputs`."""
            if self._state_index is None:
                context.SetContinuousState(x)
            else:
                context.SetDiscreteState(self._state_index, x)

        def GetStateVector(self, context) -> np.ndarray:
            return np.array(self._state(context))

        def UpdateHeldOutputs(self, context) -> None:
            """With a time step: sets the held ``command`` and ``signals`` to their values at
            the state in ``context`` (this system's own) with its inputs as they are.
            Without: nothing to do."""
            if self._state_index is None:
                return
            values = self.AllocateDiscreteVariables()
            self._step(context, values, 0.0)
            for index in (self._command_index, self._signals_index):
                context.SetDiscreteState(index, values.get_vector(index).CopyToVector())

        # --- evaluation ------------------------------------------------------------------

        def _state(self, context):
            return state_vector(context, self._state_index, is_float=self._is_float)

        def _activation(self, context):
            return self._activations(context)

        def _goals(self, context):
            vector = context.get_numeric_parameter(self._goal_index)
            return vector.get_value() if self._is_float else vector.CopyToVector()

        def _output(self, output, size: int):
            """Where to write an output: the port's vector in place (float), or a scratch
            array that :meth:`_done` copies in (object arrays cannot be referenced)."""
            return output.get_mutable_value() if self._is_float else km.scalar_array(T, size)

        def _done(self, output, out) -> None:
            if not self._is_float:
                output.SetFromVector(out)

        def _calc_command(self, context, output):
            out = self._output(output, self._num_commands + 1)
            self._fill_command(context, out[:-1])
            out[-1] = self._activation(context)
            self._done(output, out)

        def _calc_task_command(self, context, output):
            out = self._output(output, self._num_commands)
            self._fill_command(context, out)
            self._done(output, out)

        def _fill_command(self, context, out):
            """ydot_des of every part into ``out`` (sum_k m_k)."""
            # The task state only where a part's command reads it (a DMP's does not), as
            # declared; the state is read whole (a kernel reads the part it depends on).
            task = self._task_state.Eval(context) if self._command_reads_y else self._empty
            self._command_kernel(self._ints, self._data, self._goals(context), task,
                                 self._state(context), self._scratch, out)

        def _calc_signals(self, context, output):
            out = self._output(output, 3)
            self._signals_kernel(
                self._ints, self._data, self._goals(context), self._task_state.Eval(context),
                self._situation.Eval(context) if self._situation is not None else self._empty,
                self._grasp.Eval(context) if self._grasp is not None else self._empty,
                self._state(context), self._scratch, out)
            self._done(output, out)

        def _advance(self, context, dt, out):
            """The state's rates (dt 0) or next value (dt > 0) into ``out``."""
            port = self._task_state
            if dt > 0 and self._next_task_state.HasValue(context):
                port = self._next_task_state
            task = port.Eval(context)
            x = self._state(context)
            finite = self._advance_kernel(
                self._ints, self._data,
                self._goals(context) if self._advance_reads_goal else self._empty, task, x,
                self._activation(context), self._command.Eval(context),
                self._grasp.Eval(context) if self._grasp is not None else self._empty, dt,
                self._scratch, out)
            if not finite:
                raise SimulationDivergedError(
                    f"t = {context.get_time():.6g} s: movement primitive '{self.get_name()}' "
                    f"has a non-finite state {'update' if dt > 0 else 'derivative'} "
                    f"(task_state = {task}, state = {np.asarray(x)})"
                )

        def _derivatives(self, context, derivatives):
            out = km.scalar_array(T, self._num_states)
            self._advance(context, 0.0, out)
            derivatives.get_mutable_vector().SetFromVector(out)

        def DoCalcTimeDerivatives(self, context, derivatives):
            # A Diagram asks every subsystem, also one whose state is discrete.
            if self._state_index is None:
                self._calc_derivatives(context, derivatives)

        def _update(self, context, discrete_state):
            self._step(context, discrete_state, self._time_step)

        def _step(self, context, discrete_state, dt: float, x=None) -> None:
            """The outputs of this step and the state of the next (dt 0: the outputs only,
            the state as it is) into ``discrete_state``; the state is ``x`` if given, else
            the context's."""
            task = self._task_state.Eval(context)
            next_task = (self._next_task_state.Eval(context)
                         if dt > 0 and self._next_task_state.HasValue(context) else task)
            if x is None:
                x = self._state(context)
            groups = (self._command_index, self._signals_index, self._state_index)
            if self._is_float:
                command, signals, x_next = (discrete_state.get_mutable_value(i) for i in groups)
            else:
                command, signals, x_next = (
                    km.scalar_array(T, size) for size in (self._num_commands + 1, 3,
                                                          self._num_states))
            finite = self._update_kernel(
                self._ints, self._data, self._goals(context), task, next_task,
                self._situation.Eval(context) if self._situation is not None else self._empty,
                self._grasp.Eval(context) if self._grasp is not None else self._empty, x,
                self._activation(context), dt, self._scratch, command, signals, x_next)
            if dt == 0:
                x_next[:] = x
            if not finite:
                raise SimulationDivergedError(
                    f"t = {context.get_time():.6g} s: movement primitive '{self.get_name()}' "
                    f"has a non-finite state update (task_state = {task}, state = "
                    f"{np.asarray(x)})"
                )
            if not self._is_float:
                for i, value in zip(groups, (command, signals, x_next), strict=True):
                    discrete_state.set_value(i, value)

        def _initial(self, context):
            grasp = self._grasp.Eval(context) if self._grasp is not None else None
            return self.InitialState(np.asarray(self._task_state.Eval(context), dtype=float),
                                     grasp)

        def _initialize_discrete(self, context, discrete_state):
            # The initial state, then this step's outputs from it.
            x = self._initial(context)
            discrete_state.set_value(self._state_index, x)
            self._step(context, discrete_state, 0.0, x)

        def _initialize_continuous(self, context, state):
            state.get_mutable_continuous_state().get_mutable_vector().SetFromVector(
                self._initial(context))

    return Impl


#: The float instantiation of :func:`MovementPrimitive_`.
MovementPrimitive = MovementPrimitive_[None]


def LinearAttractorPrimitive(config: LinearAttractorConfig, **kwargs) -> MovementPrimitive:
    """A single-part :class:`MovementPrimitive` of a saturated linear attractor (the MPs of
    the paper's experiments): ydot_des = sat(K (y* - y)), g = min(1, |y* - y| / goal_range)
    (:class:`~drake_hds.primitives.laws.LinearAttractorLaw`). Keyword arguments go to
    MovementPrimitive."""
    return MovementPrimitive([LinearAttractorLaw(config)], name=config.name, **kwargs)


def OrientationAttractorPrimitive(config: OrientationAttractorConfig,
                                  **kwargs) -> MovementPrimitive:
    """A single-part :class:`MovementPrimitive` of the attractor on an orientation
    (:class:`~drake_hds.primitives.laws.OrientationAttractorLaw`)."""
    return MovementPrimitive([OrientationAttractorLaw(config)], name=config.name, **kwargs)


def DmpPrimitive(config: DmpConfig, **kwargs) -> MovementPrimitive:
    """A single-part :class:`MovementPrimitive` of a discrete DMP
    (:class:`~drake_hds.primitives.laws.DmpLaw`)."""
    return MovementPrimitive([DmpLaw(config)], name=config.name, **kwargs)


def FingersOpenPrimitive(config: FingersConfig, **kwargs) -> MovementPrimitive:
    """Fingers Open: a saturated linear attractor on the finger joint angles, towards the open
    posture (``config.goal``)."""
    config.validate()
    return MovementPrimitive([LinearAttractorLaw(config.as_attractor())], name=config.name,
                             **kwargs)


def FingersClosePrimitive(config: FingersConfig, **kwargs) -> MovementPrimitive:
    """Fingers Close: closes the fingers until the measured grasping force is reached
    (:class:`~drake_hds.primitives.laws.FingersCloseLaw`); reads ``grasp`` [F, L]."""
    return MovementPrimitive([FingersCloseLaw(config)], name=config.name, **kwargs)


def connect_task_state(
    builder: DiagramBuilder,
    *,
    y: OutputPort,
    ydot: OutputPort,
    primitive: MovementPrimitive,
) -> Multiplexer | None:
    """Connects a task coordinate's ``y`` and ``ydot`` outputs to a single-part MP's
    ``task_state``.

    If ``y`` and ydot are the outputs of one
    :class:`~drake_hds.primitives.task_coordinates.TaskCoordinateSystem`, its ``task_state``
    output ([y; ydot], which depends on the plant state only) is connected and None is
    returned. Otherwise a Multiplexer that stacks [y; ydot] is added and returned. Raises
    ValueError if the sizes do not match the MP's y.
    """
    from drake_hds.primitives.task_coordinates import TaskCoordinateSystem

    n, m = primitive.num_y, primitive.num_ydot
    if y.size() != n or ydot.size() != m:
        sizes = f"{n}" if n == m else f"{n} and {m}"
        raise ValueError(
            f"connect_task_state: primitive '{primitive.get_name()}' expects y and ydot of size "
            f"{sizes}, got y of size {y.size()} and ydot of size {ydot.size()}"
        )
    source = y.get_system()
    if (
        isinstance(source, TaskCoordinateSystem)
        and ydot.get_system() is source
        and y.get_index() == source.get_y_output_port().get_index()
        and ydot.get_index() == source.get_ydot_output_port().get_index()
    ):
        builder.Connect(
            source.get_task_state_output_port(), primitive.get_task_state_input_port()
        )
        return None
    mux = builder.AddSystem(Multiplexer([n, m]))
    mux.set_name(f"{primitive.get_name()}.task_state_mux")
    builder.Connect(y, mux.get_input_port(0))
    builder.Connect(ydot, mux.get_input_port(1))
    builder.Connect(mux.get_output_port(0), primitive.get_task_state_input_port())
    return mux


__all__ = [
    "DmpPrimitive",
    "FingersClosePrimitive",
    "FingersOpenPrimitive",
    "InputLayout",
    "LinearAttractorPrimitive",
    "MovementPrimitive",
    "MovementPrimitive_",
    "OrientationAttractorPrimitive",
    "connect_task_state",
]
