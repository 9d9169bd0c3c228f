"""The movement-primitive interface (paper Section II), in one base LeafSystem.

An MP is a dynamical system on task coordinates, ydot_des = f(y, p_DS) (Eq. 1), extended by
an activation input a and three signals in [0, 1] for the activation dynamics: goal distance
g, responsibility r and prediction error p. Subclasses supply f, g and any internal state of
their DS; the base class owns the ports, the prediction y_hat and p, r, and the checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import Multiplexer

from drake_hds.errors import SimulationDivergedError
from drake_hds.primitives.config import PredictionConfig, ResponsibilityConfig
from drake_hds.primitives.responsibility import ResponsibilityModel
from drake_hds.primitives.task_coordinates import TaskCoordinateSystem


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

    Subclasses implement :meth:`_calc_ydot_des` and :meth:`_calc_goal_distance`, and, where
    they have a DS state, :meth:`_calc_ds_derivatives` and :meth:`_initialize_ds_state`.
    """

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
        self._ds_initial_state = np.asarray(ds_initial_state, dtype=float)
        self._num_ds = self._ds_initial_state.size
        self._command_uses_task_state = bool(command_uses_task_state)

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

    def InitializeFromTaskState(self, context, y: Sequence[float]) -> None:
        """Sets the MP's state as Simulator initialisation would, for task coordinate y."""
        xc = context.get_mutable_continuous_state_vector()
        x = xc.CopyToVector()
        x[: self._n] = y
        x[self._n :] = self._initialize_ds_state(context, np.asarray(y, float))
        xc.SetFromVector(x)

    def _goal(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self._goal_index).value()

    # ---------------------------------------------------------------------------------------
    # Subclass hooks.

    def _calc_ydot_des(self, context, y: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """ydot_des = f(y, DS state) (n,). y is None if command_uses_task_state is False."""
        raise NotImplementedError

    def _calc_goal_distance(self, context, y: np.ndarray, xc: np.ndarray) -> float:
        """g before clipping to [0, 1]."""
        raise NotImplementedError

    def _prediction_rate(self, y_hat: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d(y_hat)/dt (n,) for a task velocity v (m,), before the correction; v itself."""
        return v

    def _prediction_distance(self, y: np.ndarray, y_hat: np.ndarray) -> float:
        """|y - y_hat| in the units of error_scale."""
        e = y - y_hat
        return float(np.sqrt(e @ e))

    def _calc_extra_prediction_error(self, context, xc: np.ndarray) -> float:
        """A subclass's further prediction-error term (e.g. a force drop); 0 by default."""
        return 0.0

    def _calc_ds_derivatives(
        self, context, y: np.ndarray, ydot: np.ndarray, xc: np.ndarray, a: float
    ) -> np.ndarray:
        """Derivatives of the DS state (num_ds,). May use a: derivatives are not outputs."""
        return self._ds_initial_state[:0]

    def _initialize_ds_state(self, context, y: np.ndarray) -> np.ndarray:
        """DS state at initialisation, given the measured y."""
        return self._ds_initial_state.copy()

    # ---------------------------------------------------------------------------------------
    # Dynamics and outputs.

    def _on_initialize(self, context, state) -> None:
        y = self._task_state.Eval(context)[: self._n]
        x = np.concatenate([y, self._initialize_ds_state(context, y)])
        state.get_mutable_continuous_state().get_mutable_vector().SetFromVector(x)

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        n = self._n
        xc = context.get_continuous_state_vector().value()
        task = self._task_state.Eval(context)
        a = min(1.0, max(0.0, self._activation.Eval(context)[0]))
        y = task[:n]
        ydot = task[n:]
        ydot_des = self._task_command.Eval(context)
        T_p = self._T_p
        if self._rate_is_velocity:
            # The same operations as below, on Python floats (n is small).
            t, y_hat, v_des = task.tolist(), xc.tolist(), ydot_des.tolist()
            b = 1.0 - a
            yhat_dot = [a * v_des[i] + b * t[n + i] + (t[i] - y_hat[i]) / T_p for i in range(n)]
        else:
            y_hat = xc[:n]
            v_expected = self._prediction_rate(y_hat, a * ydot_des + (1.0 - a) * ydot)
            yhat_dot = v_expected + (y - y_hat) / T_p
        if self._num_ds:
            xdot = np.concatenate([yhat_dot, self._calc_ds_derivatives(context, y, ydot, xc, a)])
        else:
            xdot = yhat_dot
        total = sum(xdot) if isinstance(xdot, list) else sum(xdot.tolist())
        # A finite sum means every element is finite (inf and nan propagate through sums);
        # only otherwise is each element checked.
        if not math.isfinite(total) and not np.isfinite(xdot).all():
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s: movement primitive '{self.get_name()}' "
                f"has a non-finite state derivative (task_state = {task}, state = {xc})"
            )
        derivatives.SetFromVector(xdot)

    def _calc_task_command(self, context, output) -> None:
        xc = context.get_continuous_state_vector().value()
        y = self._task_state.Eval(context)[: self._n] if self._command_uses_task_state else None
        output.SetFromVector(self._calc_ydot_des(context, y, xc))

    def _calc_command_weight(self, context, output) -> None:
        a = self._activation.Eval(context)[0]
        output.SetAtIndex(0, min(1.0, max(0.0, a)))

    def _calc_goal_distance_output(self, context, output) -> None:
        xc = context.get_continuous_state_vector().value()
        y = self._task_state.Eval(context)[: self._n]
        g = self._calc_goal_distance(context, y, xc)
        output.SetAtIndex(0, min(1.0, max(0.0, g)))

    def _calc_responsibility(self, context, output) -> None:
        model = self._responsibility_model
        if self._situation is not None:
            r = model(self._situation.Eval(context))
        elif model.source == "task_state":
            r = model(self._task_state.Eval(context)[: self._n])
        else:
            r = model(None)
        output.SetAtIndex(0, r)

    def _calc_prediction_error_output(self, context, output) -> None:
        n = self._n
        xc = context.get_continuous_state_vector().value()
        p = self._prediction_distance(self._task_state.Eval(context)[:n], xc[:n])
        p *= self._inv_error_scale
        extra = self._calc_extra_prediction_error(context, xc)
        output.SetAtIndex(0, min(1.0, max(p, extra)))

    def _calc_y_hat(self, context, output) -> None:
        output.SetFromVector(context.get_continuous_state_vector().value()[: self._n])

    def _calc_state(self, context, output) -> None:
        output.SetFromVector(context.get_continuous_state_vector().value())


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
