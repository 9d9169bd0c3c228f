"""The movement-primitive interface (paper Section II), in one base LeafSystem.

An MP is a dynamical system on task coordinates, ydot_des = f(y, p_DS) (Eq. 1), extended by
an activation input a and three signals in [0, 1] for the activation dynamics: goal distance
g, responsibility r and prediction error p. Subclasses supply f, g and any internal state of
their DS; the base class owns the ports, the prediction y_hat and p, r, and the checks.

The equations are written once, generic in the scalar type: the LeafSystem evaluates them on
floats (the reference, with its checks), and :meth:`MovementPrimitive.MakeSymbolicSystem`
evaluates the same functions on ``pydrake.symbolic.Expression`` into a C++
``SymbolicVectorSystem`` (a :class:`SymbolicPrimitive`), for hierarchies where a Python
callback per primitive and step costs too much. :func:`activation_or` combines the
activations of several parents.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from pydrake.symbolic import Expression, Variable
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import Multiplexer, SymbolicVectorSystem

from drake_hds.errors import SimulationDivergedError
from drake_hds.primitives import scalar_math as sm
from drake_hds.primitives.config import PredictionConfig, ResponsibilityConfig
from drake_hds.primitives.responsibility import ResponsibilityModel
from drake_hds.primitives.task_coordinates import TaskCoordinateSystem

#: The default of :meth:`MovementPrimitive.InitialState`'s extra_inputs: none.
_NO_INPUTS: Mapping[str, Sequence[float]] = MappingProxyType({})


class MovementPrimitive(LeafSystem):
    """Base of every movement primitive: the extended MP interface of paper Section II.

    .. pydrake_system::

        name: MovementPrimitive
        input_ports:
        - activation
        - task_state
        - situation (only if the responsibility model reads it)
        - <extra inputs of a subclass, e.g. grasp_force>
        output_ports:
        - task_command
        - command_weight
        - goal_distance
        - responsibility
        - prediction_error
        - y_hat
        - state

    Ports (n = num_y, the size of the task coordinate y; m = num_ydot, the size of its rate):

    - ``activation`` (1): a in [0, 1] (values outside are clipped).
    - ``task_state`` (n + m): [y; ydot], the task coordinate and its measured rate (for vector
      coordinates m = n and ydot = d/dt y; for an orientation y is a quaternion and ydot an
      angular velocity); :func:`connect_task_state` wires a task-coordinate system's ``y`` and
      ``ydot`` outputs to it.
    - ``situation`` (m): the vector that the responsibility model reads (for instance the
      object position in the robot base frame), declared only for models with
      ``source: situation``.
    - ``task_command`` (m): ydot_des = f(y), the desired task velocity of Eq. 1, *not* scaled
      by a. The controller weights it by ``command_weight``.
    - ``command_weight`` (1): a clipped to [0, 1], the diagonal entry of W_y in Eq. 2 for this
      task. With a = 0 the MP commands nothing: its task has zero weight.
    - ``goal_distance`` (1): g in [0, 1], 0 at the goal (per subclass).
    - ``responsibility`` (1): r in [0, 1] from the responsibility model.
    - ``prediction_error`` (1): p in [0, 1] (below).
    - ``y_hat`` (n): the prediction.
    - ``state`` (all continuous state): [y_hat; DS state], so that a look-ahead can copy it.

    Prediction, the continuous-time form of the paper's y_hat = y + dt * ydot. The state
    y_hat follows what the MP expects the coordinate to do, corrected towards the observation
    with time constant T_p (``prediction.time_constant``)::

        d(y_hat)/dt = a * ydot_des + (1 - a) * ydot + (y - y_hat) / T_p
        p           = min(1, |y - y_hat| / error_scale)   (+ subclass terms, e.g. force)

    (for an orientation the velocity term is mapped to quaternion rates and |y - y_hat| is the
    angle between the two orientations; see :class:`OrientationAttractorPrimitive`).

    The error e = y - y_hat obeys de/dt = (ydot - v_exp) - e / T_p with expected velocity
    v_exp = a ydot_des + (1 - a) ydot. So (i) in steady motion e = T_p (ydot - v_exp), the
    paper's dt (ydot_observed - ydot_commanded) with T_p in the place of dt: an active MP whose
    command is not followed (the object is pushed, the hand is blocked) sees p grow; (ii) a jump
    of y that ydot does not explain (the object is displaced) makes e jump by the displacement
    at once and decay as exp(-t / T_p) once the motion follows the command again; (iii) an
    inactive MP (a = 0) expects nothing of its own, so only such unexplained jumps raise its p.
    The expected velocity uses a, but only in the derivative: g, r and p are computed from the
    state and the task state (and subclass inputs), never from the activation input, so an MP
    and its activation dynamics form no algebraic loop.

    Initialisation: at Simulator initialisation the MP sets y_hat = y from its task_state
    input (and its DS state, per subclass), so that p starts at 0. A look-ahead that copies
    states should suppress initialisation events.

    The equations are written once, generic in the scalar type (Python floats or
    ``pydrake.symbolic.Expression``, see :mod:`drake_hds.primitives.scalar_math`): the calc
    callbacks of this LeafSystem evaluate them on floats, and :meth:`MakeSymbolicSystem`
    evaluates them on Expressions to build an equivalent C++ ``SymbolicVectorSystem``.
    Subclasses implement the hooks :meth:`_command` and :meth:`_raw_goal_distance`, and, where
    they have a DS state, :meth:`_ds_derivatives` and :meth:`_ds_initial_state`; each takes
    and returns lists of scalars of either type.
    """

    #: Whether the derivatives read the task_command output (False: the subclass's
    #: :meth:`_expected_rate` evaluates the command in a form of its own).
    _rate_reads_command = True

    def __init__(
        self,
        *,
        name: str,
        goal: Sequence[float],
        prediction: PredictionConfig,
        responsibility: ResponsibilityConfig,
        ds_initial_state: Sequence[float] = (),
        command_uses_task_state: bool = True,
        command_uses_state: bool = True,
        extra_inputs: Sequence[tuple[str, int]] = (),
        prediction_uses_extra_inputs: bool = False,
        num_ydot: int | None = None,
    ):
        """Declares the interface.

        Args:
            name: the system's name.
            goal: y* (n,), a numeric parameter of the context (see :meth:`SetGoal`).
            prediction: T_p and error scale of the prediction.
            responsibility: the responsibility model.
            ds_initial_state: default values of the DS state that follows y_hat in the
                continuous state (empty for a memoryless DS such as the linear attractor).
            command_uses_task_state: False if ydot_des depends on the MP's state only (a DMP),
                which lets the command feed a kinematic plant without an algebraic loop.
            command_uses_state: False if ydot_des does not read the continuous state (the
                attractors): the command then stays cached while only the state changes.
            extra_inputs: (name, size) of further vector inputs that g (and p, if
                prediction_uses_extra_inputs) may read; never the activation.
            prediction_uses_extra_inputs: whether p reads the extra inputs.
            num_ydot: m, the size of ydot and of the command; default n. A subclass with
                m != n (an orientation, y a quaternion and ydot an angular velocity) overrides
                :meth:`_prediction_rate` and :meth:`_prediction_distance`.
        """
        super().__init__()
        prediction.validate()
        self.set_name(name)
        n = len(goal)
        m = n if num_ydot is None else int(num_ydot)
        self._n = n
        self._m = m
        self._T_p = float(prediction.time_constant)
        # A subclass that keeps v as the rate (vector coordinates) skips the call.
        self._rate_is_velocity = type(self)._prediction_rate is MovementPrimitive._prediction_rate
        self._inv_error_scale = 1.0 / float(prediction.error_scale)
        self._responsibility_model = ResponsibilityModel(responsibility)
        self._ds_default = [float(v) for v in ds_initial_state]
        self._num_ds = len(self._ds_default)
        self._default_goal = [float(v) for v in goal]
        self._command_uses_task_state = bool(command_uses_task_state)
        self._prediction_uses_extra_inputs = bool(prediction_uses_extra_inputs)

        # Inputs.
        self._activation = self.DeclareVectorInputPort("activation", 1)
        self._task_state = self.DeclareVectorInputPort("task_state", n + m)
        self._situation = None
        if self._responsibility_model.needs_situation_input:
            self._situation = self.DeclareVectorInputPort(
                "situation", self._responsibility_model.situation_size
            )
        self._extra_inputs = {
            input_name: self.DeclareVectorInputPort(input_name, size)
            for input_name, size in extra_inputs
        }

        # Parameters and state.
        self._goal_index = self.DeclareNumericParameter(BasicVector(np.asarray(goal, float)))
        self.DeclareContinuousState(n + self._num_ds)
        self.DeclareInitializationUnrestrictedUpdateEvent(update=self._on_initialize)

        # Outputs with narrow prerequisites: nothing of g, r, p reads the activation input.
        xc = self.xc_ticket()
        task = self._task_state.ticket()
        params = self.all_parameters_ticket()
        extra = {port.ticket() for port in self._extra_inputs.values()}
        command_prereqs = (
            {params}
            | ({xc} if command_uses_state else set())
            | ({task} if command_uses_task_state else set())
        )
        # ydot_des once per context: the derivatives read the (cached) task_command output.
        self._task_command = self.DeclareVectorOutputPort(
            "task_command", m, self._calc_task_command, prerequisites_of_calc=command_prereqs
        )
        self._command_weight = self.DeclareVectorOutputPort(
            "command_weight",
            1,
            self._calc_command_weight,
            prerequisites_of_calc={self._activation.ticket()},
        )
        self._goal_distance = self.DeclareVectorOutputPort(
            "goal_distance",
            1,
            self._calc_goal_distance_output,
            prerequisites_of_calc={xc, task, params} | extra,
        )
        r_prereqs = {task}
        if self._situation is not None:
            r_prereqs = {self._situation.ticket()}
        elif self._responsibility_model.source != "task_state":
            r_prereqs = {self.nothing_ticket()}
        self._responsibility = self.DeclareVectorOutputPort(
            "responsibility", 1, self._calc_responsibility, prerequisites_of_calc=r_prereqs
        )
        self._prediction_error = self.DeclareVectorOutputPort(
            "prediction_error",
            1,
            self._calc_prediction_error_output,
            prerequisites_of_calc={xc, task} | (extra if prediction_uses_extra_inputs else set()),
        )
        self._y_hat = self.DeclareVectorOutputPort(
            "y_hat", n, self._calc_y_hat, prerequisites_of_calc={xc}
        )
        self._state = self.DeclareVectorOutputPort(
            "state", n + self._num_ds, self._calc_state, prerequisites_of_calc={xc}
        )

    # ---------------------------------------------------------------------------------------
    # Port accessors.

    @property
    def num_y(self) -> int:
        return self._n

    @property
    def num_ydot(self) -> int:
        return self._m

    def get_activation_input_port(self):
        return self._activation

    def get_task_state_input_port(self):
        return self._task_state

    def get_situation_input_port(self):
        """The ``situation`` input, or None if the responsibility model does not read one."""
        return self._situation

    def get_extra_input_port(self, name: str):
        return self._extra_inputs[name]

    def extra_input_names(self) -> list[str]:
        """The names of the extra inputs (constructor's ``extra_inputs``), in their order."""
        return list(self._extra_inputs)

    def get_task_command_output_port(self) -> OutputPort:
        return self._task_command

    def get_command_weight_output_port(self) -> OutputPort:
        return self._command_weight

    def get_goal_distance_output_port(self) -> OutputPort:
        return self._goal_distance

    def get_responsibility_output_port(self) -> OutputPort:
        return self._responsibility

    def get_prediction_error_output_port(self) -> OutputPort:
        return self._prediction_error

    def get_y_hat_output_port(self) -> OutputPort:
        return self._y_hat

    def get_state_output_port(self) -> OutputPort:
        return self._state

    # ---------------------------------------------------------------------------------------
    # Context helpers.

    def GetGoal(self, context) -> np.ndarray:
        """y* in this context."""
        return context.get_numeric_parameter(self._goal_index).CopyToVector()

    def SetGoal(self, context, goal: Sequence[float]) -> None:
        """Sets y* in this context (for instance a new goal for a DMP)."""
        goal = np.asarray(goal, dtype=float)
        if goal.shape != (self._n,) or not np.all(np.isfinite(goal)):
            raise ValueError(
                f"{self.get_name()}: goal: expected {self._n} finite numbers, got {goal!r}"
            )
        context.get_mutable_numeric_parameter(self._goal_index).SetFromVector(goal)

    def InitialState(
        self, y: Sequence[float], extra_inputs: Mapping[str, Sequence[float]] = _NO_INPUTS
    ) -> np.ndarray:
        """The continuous state that Simulator initialisation sets for a measured y.

        [y_hat = y; the DS's initial state]; a subclass's DS state may read its extra inputs
        (Fingers Close starts F_hat at the measured ``grasp_force``), given by name in
        ``extra_inputs``. The initialisation event of this system uses it, and so does a
        builder that initialises the state of :meth:`MakeSymbolicSystem`'s system.
        """
        y = np.asarray(y, dtype=float)
        if y.shape != (self._n,):
            raise ValueError(
                f"{self.get_name()}: InitialState: y: expected {self._n} numbers, got {y!r}"
            )
        extra = {name: sm.as_list(np.asarray(v, dtype=float)) for name, v in extra_inputs.items()}
        ds = self._ds_initial_state(y.tolist(), extra)
        return np.concatenate([y, np.asarray(ds, dtype=float)])

    def InitializeFromTaskState(self, context, y: Sequence[float]) -> None:
        """Sets the MP's state as Simulator initialisation would, for task coordinate y."""
        context.SetContinuousState(self.InitialState(y, self._extra_values(context)))

    def _goal(self, context) -> list[float]:
        return context.get_numeric_parameter(self._goal_index).value().tolist()

    def _extra_values(self, context) -> dict[str, list[float]]:
        return {name: port.Eval(context).tolist() for name, port in self._extra_inputs.items()}

    # ---------------------------------------------------------------------------------------
    # Subclass hooks: the equations, generic in the scalar type. Vectors are lists of floats
    # or of Expressions: goal y* (n), x the continuous state [y_hat; DS state], y and ydot the
    # task state, a the activation in [0, 1], extra the extra inputs by name.

    def _command(self, goal: list, y: list | None, x: list) -> list:
        """ydot_des = f(y, DS state) (m). y is None if command_uses_task_state is False."""
        raise NotImplementedError(f"{type(self).__name__} does not implement _command")

    def _raw_goal_distance(self, goal: list, y: list, x: list, extra: dict):
        """g before clipping to [0, 1]."""
        raise NotImplementedError(f"{type(self).__name__} does not implement _raw_goal_distance")

    def _prediction_rate(self, y_hat: list, v: list) -> list:
        """d(y_hat)/dt (n) for a task velocity v (m), before the correction; v itself."""
        return v

    def _prediction_distance(self, y: list, y_hat: list):
        """|y - y_hat| in the units of error_scale."""
        return sm.norm([y_i - y_hat_i for y_i, y_hat_i in zip(y, y_hat, strict=True)])

    def _expected_rate(self, goal: list, x: list, task: list, a, ydot_des: list | None) -> list:
        """d(y_hat)/dt before the correction: the rate of v_exp = a ydot_des + (1 - a) ydot.

        ydot_des is None if the subclass sets ``_rate_reads_command = False`` (it then
        evaluates its command itself, in a form that suits it).
        """
        b = 1.0 - a
        v = [a * v_des + b * v for v_des, v in zip(ydot_des, task[self._n :], strict=True)]
        return self._prediction_rate(x[: self._n], v)

    def _extra_prediction_error(self, x: list, extra: dict):
        """A subclass's further prediction-error term (e.g. a force drop), or None."""
        return None

    def _ds_derivatives(
        self, goal: list, y: list, ydot: list, x: list, a, extra: dict
    ) -> list:
        """Derivatives of the DS state (num_ds). May use a: derivatives are not outputs."""
        return []

    def _ds_initial_state(self, y: list[float], extra: dict[str, list[float]]) -> list[float]:
        """DS state at initialisation (floats), given the measured y and extra inputs."""
        return list(self._ds_default)

    # ---------------------------------------------------------------------------------------
    # The equations of the interface, from the hooks (generic in the scalar type).

    def _state_derivatives(self, goal: list, x: list, task: list, a, extra: dict, ydot_des):
        """d/dt [y_hat; DS state] for activation a (clipped), given ydot_des = _command()."""
        n = self._n
        T_p = self._T_p
        b = 1.0 - a
        if self._rate_is_velocity:
            xdot = [
                a * ydot_des[i] + b * task[n + i] + (task[i] - x[i]) / T_p for i in range(n)
            ]
        else:
            rate = self._expected_rate(goal, x, task, a, ydot_des)
            xdot = [rate[i] + (task[i] - x[i]) / T_p for i in range(n)]
        if self._num_ds:
            xdot += self._ds_derivatives(goal, task[:n], task[n:], x, a, extra)
        return xdot

    def _goal_distance_value(self, goal: list, x: list, task: list, extra: dict):
        """g in [0, 1]."""
        return sm.clip(self._raw_goal_distance(goal, task[: self._n], x, extra), 0.0, 1.0)

    def _responsibility_value(self, task: list, situation: list | None):
        """r from the responsibility model (its source: the situation or y)."""
        model = self._responsibility_model
        if self._situation is not None:
            return model(situation)
        if model.source == "task_state" and model.reads_input:
            return model(task[: self._n])
        return model(None)

    def _prediction_error_value(self, x: list, task: list, extra: dict):
        """p in [0, 1]."""
        n = self._n
        p = self._prediction_distance(task[:n], x[:n]) * self._inv_error_scale
        extra_p = self._extra_prediction_error(x, extra)
        if extra_p is not None:
            p = sm.maximum(p, extra_p)
        return sm.minimum(1.0, p)

    # ---------------------------------------------------------------------------------------
    # Dynamics and outputs of the LeafSystem: the equations on floats.

    def _on_initialize(self, context, state) -> None:
        y = self._task_state.Eval(context)[: self._n]
        x = self.InitialState(y, self._extra_values(context))
        state.get_mutable_continuous_state().get_mutable_vector().SetFromVector(x)

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        xc = context.get_continuous_state_vector().value()
        task = self._task_state.Eval(context)
        a = activation_or(self._activation.Eval(context).tolist())
        ydot_des = self._task_command.Eval(context).tolist() if self._rate_reads_command else None
        xdot = self._state_derivatives(
            self._goal(context),
            xc.tolist(),
            task.tolist(),
            a,
            self._extra_values(context) if self._extra_inputs else {},
            ydot_des,
        )
        # A finite sum means every element is finite (inf and nan propagate through sums);
        # only otherwise is each element checked.
        if not math.isfinite(sum(xdot)) and not np.isfinite(xdot).all():
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s: movement primitive '{self.get_name()}' "
                f"has a non-finite state derivative (task_state = {task}, state = {xc})"
            )
        derivatives.SetFromVector(xdot)

    def _calc_task_command(self, context, output) -> None:
        x = context.get_continuous_state_vector().value().tolist()
        y = (
            self._task_state.Eval(context)[: self._n].tolist()
            if self._command_uses_task_state
            else None
        )
        output.SetFromVector(self._command(self._goal(context), y, x))

    def _calc_command_weight(self, context, output) -> None:
        output.SetAtIndex(0, activation_or(self._activation.Eval(context).tolist()))

    def _calc_goal_distance_output(self, context, output) -> None:
        x = context.get_continuous_state_vector().value().tolist()
        task = self._task_state.Eval(context).tolist()
        extra = self._extra_values(context) if self._extra_inputs else {}
        output.SetAtIndex(0, self._goal_distance_value(self._goal(context), x, task, extra))

    def _calc_responsibility(self, context, output) -> None:
        if self._situation is not None:
            r = self._responsibility_value(None, self._situation.Eval(context).tolist())
        elif self._responsibility_model.source == "task_state":
            r = self._responsibility_value(self._task_state.Eval(context).tolist(), None)
        else:
            r = self._responsibility_value(None, None)
        output.SetAtIndex(0, r)

    def _calc_prediction_error_output(self, context, output) -> None:
        x = context.get_continuous_state_vector().value().tolist()
        task = self._task_state.Eval(context).tolist()
        extra = self._extra_values(context) if self._prediction_uses_extra_inputs else {}
        output.SetAtIndex(0, self._prediction_error_value(x, task, extra))

    def _calc_y_hat(self, context, output) -> None:
        output.SetFromVector(context.get_continuous_state_vector().value()[: self._n])

    def _calc_state(self, context, output) -> None:
        output.SetFromVector(context.get_continuous_state_vector().value())

    # ---------------------------------------------------------------------------------------
    # The same equations on Expressions: a C++ system.

    def SymbolicEquations(
        self, activation, *, goal: Sequence[float] | None = None
    ) -> PrimitiveEquations:
        """This MP's equations on new symbolic variables, for an activation expression.

        The same functions as the LeafSystem's, evaluated once on Expression: the state
        variables (named ``<name>.x[i]``), the input variables by part (``task_state``, then
        ``situation`` if the responsibility model reads it, then the extra inputs), and
        d/dt x, ydot_des, g, r, p in them and in ``activation`` (an expression in the caller's
        variables, e.g. :func:`activation_or` of the parents' activations).
        :meth:`MakeSymbolicSystem` builds its system from them; a builder can combine the
        equations of several MPs (the parts of one primitive) into one system.
        """
        goal = self._default_goal if goal is None else [float(v) for v in goal]
        if len(goal) != self._n or not all(math.isfinite(v) for v in goal):
            raise ValueError(
                f"{self.get_name()}: SymbolicEquations: goal: expected {self._n} finite "
                f"numbers, got {goal!r}"
            )
        name = self.get_name()
        n, m, num_ds = self._n, self._m, self._num_ds

        def variables(label: str, size: int) -> list[Variable]:
            return [Variable(f"{name}.{label}[{i}]") for i in range(size)]

        x_vars = variables("x", n + num_ds)
        input_parts: list[tuple[str, list[Variable]]] = [
            ("task_state", variables("task_state", n + m)),
        ]
        if self._situation is not None:
            input_parts.append(("situation", variables("situation", self._situation.size())))
        for input_name, port in self._extra_inputs.items():
            input_parts.append((input_name, variables(input_name, port.size())))
        u = {part: [Expression(v) for v in part_vars] for part, part_vars in input_parts}
        x = [Expression(v) for v in x_vars]
        task = u["task_state"]
        extra = {input_name: u[input_name] for input_name in self._extra_inputs}
        a = sm.to_expression(activation)
        y = task[:n] if self._command_uses_task_state else None
        ydot_des = self._command(goal, y, x)
        xdot = self._state_derivatives(goal, x, task, a, extra, ydot_des)
        return PrimitiveEquations(
            state=x_vars,
            inputs=input_parts,
            dynamics=[sm.to_expression(e) for e in xdot],
            activation=a,
            task_command=[sm.to_expression(e) for e in ydot_des],
            goal_distance=sm.to_expression(self._goal_distance_value(goal, x, task, extra)),
            responsibility=sm.to_expression(
                self._responsibility_value(task, u.get("situation"))),
            prediction_error=sm.to_expression(self._prediction_error_value(x, task, extra)),
        )

    def MakeSymbolicSystem(
        self, num_parents: int = 1, *, goal: Sequence[float] | None = None
    ) -> SymbolicPrimitive:
        """This MP's equations as a C++ ``SymbolicVectorSystem``, for a fast hierarchy.

        The system evaluates the equations of this LeafSystem (the same Python functions,
        evaluated once on ``pydrake.symbolic.Expression``), without a Python callback per
        evaluation. It has one vector input, one vector output and the continuous state of
        this MP (same order and meaning, see :meth:`InitialState`); their layout is recorded
        in the returned :class:`SymbolicPrimitive`:

        - input u = [a_1 ... a_P (the activations that the P = ``num_parents`` parents give
          the MP); task_state (n + m); situation (if the responsibility model reads it);
          the extra inputs in declaration order (``grasp_force`` of Fingers Close)]. The
          MP's activation is their probabilistic OR, :func:`activation_or`.
        - output y = [task_command (m); command_weight (1); goal_distance (1);
          responsibility (1); prediction_error (1); state (n + num_ds)]: what this system's
          ports of those names give (command_weight = the OR of the activations).

        The goal y* is baked in as constants (the config's goal, or ``goal``); the system
        has no parameters, and no initialisation event: set its initial state with
        :meth:`InitialState`. Unlike this LeafSystem, it cannot raise
        SimulationDivergedError on a non-finite derivative (NaN and inf propagate): its
        consumer (the controller) checks its inputs. Drake sees every output element as
        depending on the whole input (one port each), including g, r and p, which here read
        no activation either.

        Raises:
            ValueError: num_parents < 1, or a goal of the wrong size.
        """
        if int(num_parents) != num_parents or num_parents < 1:
            raise ValueError(
                f"{self.get_name()}: MakeSymbolicSystem: num_parents: expected an integer >= 1,"
                f" got {num_parents!r}"
            )
        num_parents = int(num_parents)
        name = self.get_name()
        n, m, num_ds = self._n, self._m, self._num_ds
        activation_vars = [Variable(f"{name}.activation[{i}]") for i in range(num_parents)]
        equations = self.SymbolicEquations(
            activation_or([Expression(v) for v in activation_vars]), goal=goal
        )
        x_vars = equations.state
        input_parts = [("activation", activation_vars), *equations.inputs]
        xdot = equations.dynamics
        outputs = [
            ("task_command", equations.task_command),
            ("command_weight", [equations.activation]),
            ("goal_distance", [equations.goal_distance]),
            ("responsibility", [equations.responsibility]),
            ("prediction_error", [equations.prediction_error]),
            ("state", [Expression(v) for v in x_vars]),
        ]
        system = SymbolicVectorSystem(
            state=np.array(x_vars, dtype=object),
            input=np.array([v for _, part_vars in input_parts for v in part_vars], dtype=object),
            dynamics=np.array([sm.to_expression(e) for e in xdot], dtype=object),
            output=np.array(
                [sm.to_expression(e) for _, values in outputs for e in values], dtype=object
            ),
        )
        system.set_name(name)
        return SymbolicPrimitive(
            system=system,
            num_parents=num_parents,
            num_y=n,
            num_ydot=m,
            num_ds=num_ds,
            inputs=_layout((part, len(part_vars)) for part, part_vars in input_parts),
            outputs=_layout((part, len(values)) for part, values in outputs),
        )


@dataclass(frozen=True)
class PrimitiveEquations:
    """An MP's equations as Expressions (:meth:`MovementPrimitive.SymbolicEquations`).

    Attributes:
        state: the continuous-state variables, [y_hat; DS state].
        inputs: (name, variables) of the inputs other than the activation, in order.
        dynamics: d/dt state.
        activation: the activation expression the equations were given.
        task_command: ydot_des (m).
        goal_distance, responsibility, prediction_error: g, r, p.
    """

    state: list
    inputs: list
    dynamics: list
    activation: Expression
    task_command: list
    goal_distance: Expression
    responsibility: Expression
    prediction_error: Expression


def activation_or(values):
    """The activation of a child of several parents: a = 1 - prod_k (1 - clip(a_k, 0, 1)).

    The probabilistic OR of the parents' activations, each clipped to [0, 1] first; for one
    parent exactly clip(a_1, 0, 1). Generic in the scalar type (floats or Expressions).
    """
    values = sm.as_list(values)
    if not values:
        raise ValueError("activation_or: expected at least one activation")
    first = sm.clip(values[0], 0.0, 1.0)
    if len(values) == 1:
        return first
    rest = 1.0 - first
    for value in values[1:]:
        rest = rest * (1.0 - sm.clip(value, 0.0, 1.0))
    return 1.0 - rest


def _layout(parts) -> tuple[tuple[str, slice], ...]:
    layout, offset = [], 0
    for part, size in parts:
        layout.append((part, slice(offset, offset + size)))
        offset += size
    return tuple(layout)


@dataclass(frozen=True)
class SymbolicPrimitive:
    """A movement primitive as a ``SymbolicVectorSystem``, and the layout of its vectors.

    Made by :meth:`MovementPrimitive.MakeSymbolicSystem`. ``inputs`` and ``outputs`` list the
    parts of the input vector u and of the output vector y in order, each as (name, slice):
    inputs ``activation`` (num_parents), ``task_state`` (n + m), ``situation`` (if read) and
    the extra inputs by name; outputs ``task_command`` (m), ``command_weight``,
    ``goal_distance``, ``responsibility``, ``prediction_error`` (1 each) and ``state``
    (n + num_ds, [y_hat; DS state]). :meth:`input_sizes` and :meth:`output_sizes` are the
    sizes for a Multiplexer in front of the system and a Demultiplexer after it.

    The system has no initialisation event (set its state with
    :meth:`MovementPrimitive.InitialState`) and no parameters (the goal is a constant), and it
    cannot raise on a non-finite derivative as the LeafSystem does: NaN and inf propagate to
    its outputs, so its consumer (the controller) must check what it reads.
    """

    system: SymbolicVectorSystem
    num_parents: int
    num_y: int
    num_ydot: int
    num_ds: int
    inputs: tuple[tuple[str, slice], ...]
    outputs: tuple[tuple[str, slice], ...]

    def input_slice(self, part: str) -> slice:
        """Where input ``part`` sits in u; KeyError if the system has no such input."""
        return dict(self.inputs)[part]

    def output_slice(self, part: str) -> slice:
        """Where output ``part`` sits in y; KeyError if there is no such output."""
        return dict(self.outputs)[part]

    def has_input(self, part: str) -> bool:
        return part in dict(self.inputs)

    def input_sizes(self) -> list[int]:
        return [s.stop - s.start for _, s in self.inputs]

    def output_sizes(self) -> list[int]:
        return [s.stop - s.start for _, s in self.outputs]

    @property
    def num_inputs(self) -> int:
        """The size of u."""
        return self.inputs[-1][1].stop

    @property
    def num_outputs(self) -> int:
        """The size of y."""
        return self.outputs[-1][1].stop

    @property
    def num_states(self) -> int:
        return self.num_y + self.num_ds

    @property
    def activation(self) -> slice:
        return self.input_slice("activation")

    @property
    def task_state(self) -> slice:
        return self.input_slice("task_state")

    @property
    def situation(self) -> slice | None:
        """The situation input's slice, or None if the responsibility model reads none."""
        return dict(self.inputs).get("situation")

    @property
    def task_command(self) -> slice:
        return self.output_slice("task_command")

    @property
    def command_weight(self) -> slice:
        return self.output_slice("command_weight")

    @property
    def goal_distance(self) -> slice:
        return self.output_slice("goal_distance")

    @property
    def responsibility(self) -> slice:
        return self.output_slice("responsibility")

    @property
    def prediction_error(self) -> slice:
        return self.output_slice("prediction_error")

    @property
    def state(self) -> slice:
        return self.output_slice("state")

    @property
    def y_hat(self) -> slice:
        """y_hat, the first n elements of the state output."""
        start = self.state.start
        return slice(start, start + self.num_y)


def connect_task_state(
    builder: DiagramBuilder,
    *,
    y: OutputPort,
    ydot: OutputPort,
    primitive: MovementPrimitive,
) -> Multiplexer | None:
    """Connects a task coordinate's ``y`` and ``ydot`` outputs to an MP's ``task_state``.

    If ``y`` and ``ydot`` are the outputs of one
    :class:`~drake_hds.primitives.task_coordinates.TaskCoordinateSystem`, its ``task_state``
    output ([y; ydot], which depends on the plant state only) is connected and None is
    returned. Otherwise a Multiplexer that stacks [y; ydot] is added and returned (its output
    also depends on the time, so the MP's caches are refreshed at every step). Raises
    ValueError if the sizes do not match the MP's y.
    """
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
