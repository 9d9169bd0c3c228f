"""The activation dynamics (AD): a recurrent network of bistable neurons (paper Eq. 3-12)."""


import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.symbolic import Expression, Variable
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_hds.errors import SimulationDivergedError
from drake_hds.neural.neuron import (
    STIMULUS_TERM_NAMES,
    elementwise_max,
    neuron_rate,
    reduce_max,
    reduce_min,
    sigmoid,
    stimulus_terms,
)

#: How an AD reports its own goal distance, responsibility and prediction error to its parent.
AGGREGATIONS = ("sequence", "competition")


@dataclass
class ActivationDynamicsParams:
    """Parameters of an :class:`ActivationDynamics` network of N neurons (one per child).

    Plain fields (lists, not arrays) so the dataclass loads from YAML with
    ``pydrake.common.yaml.yaml_load_typed``. Call :meth:`validated` for checked numpy arrays.

    Attributes:
        children: the names of the N children (MPs or lower ADs), one neuron each, in the
            row/column order of ``W_i`` and ``W_g``.
        W_i: (N, N) recurrent weights, row i receives. The diagonal is the self-excitation and
            must equal ``w0`` (paper Eq. 12); negative off-diagonal entries inhibit.
        W_g: (N, N) goal-distance weights, row i receives ``W_g[i, j] g_j`` (negative: neuron i
            waits for child j to reach its goal).
        tau: time constants in seconds, one per neuron, or a single value for all.
        h: resting level (h < 0).
        w0: self-excitation weight.
        beta: steepness of the logistic output function.
        kappa: weight of the cubic term (>= 0).
        w_e, w_r, w_p, w_c: weights of base excitation, responsibility, prediction error and
            predicted cost (Eq. 5, 8, 9, 10); all >= 0, the last three inhibit.
        cost_decay_time: time constant tau_c in seconds with which the cost inhibition c decays
            (Eq. 11). A per-step decay factor alpha at step dt corresponds to
            tau_c = -dt / ln(alpha).
        cost_rise_time: time constant in seconds with which c rises to f(u) C when that is
            larger (Eq. 11's "otherwise" branch, which the paper applies in one step).
        aggregation: how the AD reports g, r, p to its parent, ``"sequence"`` or
            ``"competition"``; see :class:`ActivationDynamics`.
        gate_children: false (the paper's): child i is activated by f(u_i), the neuron's
            output; true: by a_AD f(u_i), so that the children of a skill that is switched
            off are off with it, whatever their neurons' state. See :class:`ActivationDynamics`.
    """

    children: list[str] = field(default_factory=list)
    W_i: list[list[float]] = field(default_factory=list)
    W_g: list[list[float]] = field(default_factory=list)
    tau: list[float] = field(default_factory=lambda: [0.1])
    h: float = -1.8
    w0: float = 3.6
    beta: float = 5.0
    kappa: float = 0.0
    w_e: float = 2.0
    w_r: float = 4.0
    w_p: float = 4.0
    w_c: float = 0.0
    cost_decay_time: float = 1.0
    cost_rise_time: float = 0.01
    aggregation: str = "sequence"
    gate_children: bool = False

    @property
    def num_neurons(self) -> int:
        return len(self.children)

    def validated(self) -> "_ValidParams":
        """Checks every field and returns the parameters as numpy arrays.

        Raises:
            ValueError: one message naming the field and what was expected.
        """
        return _validate(self)


@dataclass(frozen=True)
class _ValidParams:
    source: ActivationDynamicsParams
    n: int
    W_i: np.ndarray
    W_i_offdiag: np.ndarray
    W_g: np.ndarray
    tau: np.ndarray


def _matrix(name: str, value, n: int) -> np.ndarray:
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"ActivationDynamicsParams.{name}: expected a {n}x{n} matrix of numbers "
                         f"({e})") from None
    if M.shape != (n, n):
        raise ValueError(
            f"ActivationDynamicsParams.{name}: expected a {n}x{n} matrix (one row and column "
            f"per child), got shape {M.shape}"
        )
    bad = np.argwhere(~np.isfinite(M))
    if bad.size:
        i, j = bad[0]
        raise ValueError(
            f"ActivationDynamicsParams.{name}[{i}][{j}]: expected a finite number, got {M[i, j]}"
        )
    return M


def _validate(p: ActivationDynamicsParams) -> _ValidParams:
    n = len(p.children)
    if n == 0:
        raise ValueError("ActivationDynamicsParams.children: expected at least one child")
    if len(set(p.children)) != n:
        dup = sorted({x for x in p.children if p.children.count(x) > 1})
        raise ValueError(
            f"ActivationDynamicsParams.children: expected unique names, {dup} repeat"
        )
    for name in ("h", "w0", "beta", "kappa", "w_e", "w_r", "w_p", "w_c", "cost_decay_time",
                 "cost_rise_time"):
        value = getattr(p, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value
        ):
            raise ValueError(
                f"ActivationDynamicsParams.{name}: expected a finite number, got {value!r}"
            )
    if p.h >= 0:
        raise ValueError(f"ActivationDynamicsParams.h: expected a resting level h < 0, got {p.h}")
    if p.beta <= 0:
        raise ValueError(f"ActivationDynamicsParams.beta: expected beta > 0, got {p.beta}")
    for name in ("kappa", "w_e", "w_r", "w_p", "w_c"):
        if getattr(p, name) < 0:
            raise ValueError(
                f"ActivationDynamicsParams.{name}: expected a value >= 0 (the term's sign is "
                f"fixed by the paper's equation), got {getattr(p, name)}"
            )
    for name in ("cost_decay_time", "cost_rise_time"):
        if getattr(p, name) <= 0:
            raise ValueError(
                f"ActivationDynamicsParams.{name}: expected a time constant > 0 s, "
                f"got {getattr(p, name)}"
            )
    if not isinstance(p.gate_children, bool):
        raise ValueError(
            f"ActivationDynamicsParams.gate_children: expected true or false, got "
            f"{p.gate_children!r}"
        )
    if p.aggregation not in AGGREGATIONS:
        raise ValueError(
            f"ActivationDynamicsParams.aggregation: expected one of {list(AGGREGATIONS)}, "
            f"got {p.aggregation!r}"
        )
    try:
        tau = np.array(p.tau, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(
            f"ActivationDynamicsParams.tau: expected 1 or {n} numbers, got {p.tau!r}"
        ) from None
    if tau.size == 1:
        tau = np.full(n, tau[0])
    if tau.size != n:
        raise ValueError(
            f"ActivationDynamicsParams.tau: expected 1 or {n} time constants (one per child), "
            f"got {tau.size}"
        )
    if not np.all(np.isfinite(tau)) or np.any(tau <= 0):
        raise ValueError(f"ActivationDynamicsParams.tau: expected finite values > 0 s, got {p.tau}")
    W_i = _matrix("W_i", p.W_i, n)
    W_g = _matrix("W_g", p.W_g, n)
    for i in range(n):
        if abs(W_i[i, i] - p.w0) > 1e-12:
            raise ValueError(
                f"ActivationDynamicsParams.W_i[{i}][{i}]: the diagonal of W_i is the "
                f"self-excitation and must equal w0 = {p.w0}, got {W_i[i, i]}"
            )
    W_i_offdiag = W_i - np.diag(np.diag(W_i))
    return _ValidParams(source=p, n=n, W_i=W_i, W_i_offdiag=W_i_offdiag, W_g=W_g, tau=tau)


@TemplateSystem.define("ActivationDynamics_")
def ActivationDynamics_(T):
    class Impl(LeafSystem_[T]):
        """A recurrent network of N bistable neurons that activates N children (paper Eq. 3-12).

        Each neuron i has a potential u_i and a cost inhibition c_i (continuous state,
        ``[u; c]``)::

            tau_i du_i/dt = -u_i - kappa u_i^3 + h + w0 f(u_i) + s_i            (Eq. 3, 12)
            f(u) = 1 / (1 + exp(-beta u))                                        (Eq. 4)
            s_i = w_e a_AD + sum_{k!=i} W_i[i,k] f(u_k) + sum_j W_g[i,j] g_j
                  - w_r (1 - r_i) - w_p p_i - w_c c_i                            (Eq. 5-10)
            dc_i/dt = max(f(u_i) C - c_i, 0) / cost_rise_time - c_i / cost_decay_time  (Eq. 11)

        The last line is the continuous-time form of Eq. 11: while the target f(u_i) C is above
        c_i, c_i rises to it quickly; otherwise c_i decays exponentially with time constant
        ``cost_decay_time`` (a per-step factor alpha at step dt is
        ``cost_decay_time = -dt / ln(alpha)``), which sustains the inhibition after C drops.
        Under a constant target the rise and decay balance at
        ``c = f(u) C decay / (decay + rise)``, i.e. within 1% of the target for the defaults.

        The outputs to the children depend on the state only, so wiring a child's g, r, p back
        into this system is not an algebraic loop.

        Signals reported to the parent, with the same meaning as an MP's (each in [0, 1]):

        - ``aggregation = "sequence"``: g is the goal distance of the last child (the sequence
          has reached its goal when its final primitive has); r is the smallest child
          responsibility (every step of the sequence must be feasible); p is the largest
          prediction error of a child that is active or has lost its responsibility,
          max_i max(f(u_i), 1 - r_i) p_i.
        - ``aggregation = "competition"``: g is the activation-weighted mean of the children's
          goal distances; r is the largest child responsibility (some option is feasible); p
          is max_i max(f(u_i), 1 - r_i) p_i as above.

        Why 1 - r_i as well as f(u_i): the event that makes a child's prediction error rise
        often takes away its responsibility too (the book that falls during Frontal's reach is
        no longer upright, so Pre-Grasp is no longer responsible). The child's own w_r then
        switches it off within about tau, while the parent's w_p needs p for about as long to
        inhibit this AD; weighted by f(u_i) alone, the error would vanish with the child and
        the AD would stay on with no child running. An inactive child that is still
        responsible (a later step of the sequence) does not count, and an inactive child's p
        decays by itself (its prediction follows the measured motion while a = 0).

        These depend on the state and the child inputs, never on ``activation``.

        **Gated children** (``gate_children``). In the paper the activation of child i is
        f(u_i), and the AD's own activation a_AD enters only as the base excitation w_e a_AD
        (Eq. 5). A neuron on its upper branch is self-sustained, so a child whose other
        stimulus terms are near 0 stays on when its skill is switched off: with the paper's
        h = -1.8 and w0 = 3.6 the neuron is bistable at s = 0, and losing w_e a_AD does not
        take it below the lower fold. When a predicted cost switches Frontal off just after
        Pre-Grasp came on, Pre-Grasp then goes on reaching for one to four seconds into the
        obstacle that the prediction saw. With ``gate_children`` the output
        ``gated_child_activation`` is a_AD f(u_i), which the hierarchy gives the children
        instead of f(u_i): they switch off with the skill, and the neurons themselves are
        unchanged (their recurrent terms still read f(u_k)). That output depends on the
        ``activation`` input, which comes from the parent's state; it does not depend on the
        child inputs, so wiring the children back is still no algebraic loop.

        .. pydrake_system::

            name: ActivationDynamics
            input_ports:
            - activation
            - child_goal_distance
            - child_responsibility
            - child_prediction_error
            - predicted_cost (optional, 0 when unconnected)
            output_ports:
            - child_activation
            - gated_child_activation (only with gate_children)
            - potential
            - cost_inhibition
            - stimulus
            - stimulus_terms
            - goal_distance
            - responsibility
            - prediction_error

        Port sizes: ``activation``, ``predicted_cost``, ``goal_distance``, ``responsibility``
        and ``prediction_error`` have size 1; ``stimulus_terms`` has size 6 N, term-major in
        the order of :data:`STIMULUS_TERM_NAMES`; all others have size N.
        """

        def _construct(self, params: ActivationDynamicsParams, converter=None):
            LeafSystem_[T].__init__(self, converter)
            valid = params.validated()
            # Keep our own copy: later changes to the caller's dataclass have no effect.
            self._params = dataclasses.replace(
                params,
                children=list(params.children),
                W_i=[list(row) for row in params.W_i],
                W_g=[list(row) for row in params.W_g],
                tau=list(params.tau),
            )
            self._valid = valid
            n = valid.n
            self._n = n
            self._is_float = T is float
            p = self._params
            initial = np.concatenate([np.full(n, p.h), np.zeros(n)])
            self.DeclareContinuousState(BasicVector_[T](initial))

            self._activation = self.DeclareVectorInputPort("activation", 1)
            self._child_goal_distance = self.DeclareVectorInputPort("child_goal_distance", n)
            self._child_responsibility = self.DeclareVectorInputPort("child_responsibility", n)
            self._child_prediction_error = self.DeclareVectorInputPort(
                "child_prediction_error", n
            )
            self._predicted_cost = self.DeclareVectorInputPort("predicted_cost", 1)

            self._calc_time_derivatives = self._quiet(self._calc_time_derivatives_impl)
            state_only = {self.xc_ticket()}
            child_inputs = {
                self.xc_ticket(),
                self._child_goal_distance.ticket(),
                self._child_responsibility.ticket(),
                self._child_prediction_error.ticket(),
            }
            self.DeclareVectorOutputPort(
                "child_activation", n, self._quiet(self._calc_child_activation),
                prerequisites_of_calc=state_only,
            )
            if p.gate_children:
                self.DeclareVectorOutputPort(
                    "gated_child_activation", n,
                    self._quiet(self._calc_gated_child_activation),
                    prerequisites_of_calc={self.xc_ticket(), self._activation.ticket()},
                )
            self.DeclareVectorOutputPort(
                "potential", n, self._quiet(self._calc_potential),
                prerequisites_of_calc=state_only,
            )
            self.DeclareVectorOutputPort(
                "cost_inhibition", n, self._quiet(self._calc_cost_inhibition),
                prerequisites_of_calc=state_only,
            )
            self.DeclareVectorOutputPort("stimulus", n, self._quiet(self._calc_stimulus))
            self.DeclareVectorOutputPort(
                "stimulus_terms", 6 * n, self._quiet(self._calc_stimulus_terms)
            )
            self.DeclareVectorOutputPort(
                "goal_distance", 1, self._quiet(self._calc_goal_distance),
                prerequisites_of_calc=child_inputs,
            )
            self.DeclareVectorOutputPort(
                "responsibility", 1, self._quiet(self._calc_responsibility),
                prerequisites_of_calc=child_inputs,
            )
            self.DeclareVectorOutputPort(
                "prediction_error", 1, self._quiet(self._calc_prediction_error),
                prerequisites_of_calc=child_inputs,
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._params, converter=converter)

        @property
        def params(self) -> ActivationDynamicsParams:
            """A copy of the parameters this system was built with."""
            return dataclasses.replace(self._params)

        @property
        def num_neurons(self) -> int:
            return self._n

        @property
        def names(self) -> list[str]:
            """The children, in neuron order."""
            return list(self._params.children)

        def get_activation_input_port(self):
            return self._activation

        def get_child_goal_distance_input_port(self):
            return self._child_goal_distance

        def get_child_responsibility_input_port(self):
            return self._child_responsibility

        def get_child_prediction_error_input_port(self):
            return self._child_prediction_error

        def get_predicted_cost_input_port(self):
            return self._predicted_cost

        # --- evaluation helpers -----------------------------------------------------------

        def _state(self, context):
            x = context.get_continuous_state_vector().CopyToVector()
            return x[: self._n], x[self._n :]

        def _terms(self, context):
            u, c = self._state(context)
            v, p = self._valid, self._params
            return stimulus_terms(
                o=sigmoid(u, p.beta),
                a_AD=self._activation.Eval(context)[0],
                g=self._child_goal_distance.Eval(context),
                r=self._child_responsibility.Eval(context),
                p=self._child_prediction_error.Eval(context),
                c=c,
                W_i_offdiag=v.W_i_offdiag,
                W_g=v.W_g,
                w_e=p.w_e,
                w_r=p.w_r,
                w_p=p.w_p,
                w_c=p.w_c,
            )

        def _cost(self, context):
            if self._predicted_cost.HasValue(context):
                return self._predicted_cost.Eval(context)[0]
            return 0.0

        # --- dynamics ---------------------------------------------------------------------

        def _quiet(self, calc):
            """``calc`` itself for float; for AutoDiffXd and Expression, ``calc`` with numpy's
            floating-point error reports off: numpy inspects the floating-point flags after
            every object-array operation and reports spurious errors for those elements."""
            if self._is_float:
                return calc

            def quiet_calc(*args):
                with np.errstate(all="ignore"):
                    calc(*args)

            return quiet_calc

        def DoCalcTimeDerivatives(self, context, derivatives):
            self._calc_time_derivatives(context, derivatives)

        def _calc_time_derivatives_impl(self, context, derivatives):
            if self._is_float:
                self._calc_time_derivatives_float(context, derivatives)
                return
            p = self._params
            u, c = self._state(context)
            s = self._terms(context).total()
            du = neuron_rate(u, s, h=p.h, w0=p.w0, beta=p.beta, kappa=p.kappa) / self._valid.tau
            target = sigmoid(u, p.beta) * self._cost(context)
            dc = (
                elementwise_max(target - c, 0.0) / p.cost_rise_time
                - c / p.cost_decay_time
            )
            xdot = np.concatenate([du, dc])
            if self._is_float and not np.all(np.isfinite(xdot)):
                raise SimulationDivergedError(
                    f"t = {context.get_time():.6g} s: non-finite time derivative in activation "
                    f"dynamics '{self.get_name()}' (check its inputs: activation, child g, r, p, "
                    f"predicted_cost)"
                )
            derivatives.get_mutable_vector().SetFromVector(xdot)

        def _calc_time_derivatives_float(self, context, derivatives):
            """The same equations as for the other scalar types, on float arrays only.

            Regrouped: W_i (with w0 on its diagonal) gives the recurrent stimulus and the
            self-excitation in one product, and the constants h - w_r are summed once.
            """
            p, v, n = self._params, self._valid, self._n
            x = context.get_continuous_state_vector().CopyToVector()
            u, c = x[:n], x[n:]
            o = 0.5 + 0.5 * np.tanh((0.5 * p.beta) * u)
            rate = (
                v.W_i @ o
                + v.W_g @ self._child_goal_distance.Eval(context)
                + p.w_r * self._child_responsibility.Eval(context)
                - p.w_p * self._child_prediction_error.Eval(context)
                - p.w_c * c
                - u
                + (p.h - p.w_r + p.w_e * self._activation.Eval(context)[0])
            )
            if p.kappa:
                rate -= p.kappa * u**3
            du = rate / v.tau
            target = o * self._cost(context)
            dc = np.maximum(target - c, 0.0) / p.cost_rise_time - c / p.cost_decay_time
            xdot = np.concatenate([du, dc])
            if not np.isfinite(xdot).all():
                raise SimulationDivergedError(
                    f"t = {context.get_time():.6g} s: non-finite time derivative in activation "
                    f"dynamics '{self.get_name()}' (check its inputs: activation, child g, r, p, "
                    f"predicted_cost)"
                )
            derivatives.SetFromVector(xdot)

        # --- outputs ----------------------------------------------------------------------

        def _calc_child_activation(self, context, output):
            u, _ = self._state(context)
            output.SetFromVector(sigmoid(u, self._params.beta))

        def _calc_gated_child_activation(self, context, output):
            u, _ = self._state(context)
            a = self._activation.Eval(context)[0]
            output.SetFromVector(a * sigmoid(u, self._params.beta))

        def _calc_potential(self, context, output):
            u, _ = self._state(context)
            output.SetFromVector(u)

        def _calc_cost_inhibition(self, context, output):
            _, c = self._state(context)
            output.SetFromVector(c)

        def _calc_stimulus(self, context, output):
            output.SetFromVector(self._terms(context).total())

        def _calc_stimulus_terms(self, context, output):
            output.SetFromVector(np.concatenate(self._terms(context)))

        def _calc_goal_distance(self, context, output):
            g = self._child_goal_distance.Eval(context)
            if self._params.aggregation == "sequence":
                output.SetFromVector([g[-1]])
                return
            u, _ = self._state(context)
            o = sigmoid(u, self._params.beta)
            output.SetFromVector([(o @ g) / (o.sum() + 1e-12)])

        def _calc_responsibility(self, context, output):
            r = self._child_responsibility.Eval(context)
            if self._params.aggregation == "sequence":
                output.SetFromVector([reduce_min(r)])
            else:
                output.SetFromVector([reduce_max(r)])

        def _calc_prediction_error(self, context, output):
            u, _ = self._state(context)
            o = sigmoid(u, self._params.beta)
            weight = elementwise_max(o, 1.0 - self._child_responsibility.Eval(context))
            output.SetFromVector([reduce_max(weight * self._child_prediction_error.Eval(context))])

    return Impl


#: The float instantiation of :func:`ActivationDynamics_`.
ActivationDynamics = ActivationDynamics_[None]


@dataclass(frozen=True)
class ActivationDynamicsExpressions:
    """The equations of one :class:`ActivationDynamics`, as symbolic expressions.

    Attributes:
        state: the state variables [u; c] (2 N), in the order of the system's state.
        derivatives: d/dt [u; c] (2 N), in the state variables and the inputs' expressions.
        outputs: output port name -> its expressions, for every output port of the system
            (``child_activation``, ``potential``, ``cost_inhibition``, ``stimulus``,
            ``stimulus_terms``, ``goal_distance``, ``responsibility``, ``prediction_error``).
    """

    state: np.ndarray
    derivatives: np.ndarray
    outputs: dict


def ActivationDynamicsAsExpressions(
    params: ActivationDynamicsParams,
    *,
    activation,
    child_goal_distance,
    child_responsibility,
    child_prediction_error,
    predicted_cost=0.0,
    name: str = "ad",
) -> ActivationDynamicsExpressions:
    """Evaluates the :class:`ActivationDynamics` system's own equations on Expression.

    The inputs are expressions (or numbers) in variables that the caller chose, for instance
    the input variables of a SymbolicVectorSystem, and can combine several signals (a
    probabilistic OR of several parents' activations, the max over a child primitive's
    parts). The ``ActivationDynamics_[Expression]`` instantiation computes the derivatives
    and outputs, so the expressions are the float system's equations, term for term.
    """
    system = ActivationDynamics_[Expression](params)
    n = system.num_neurons
    context = system.CreateDefaultContext()
    u = np.array([Variable(f"{name}.u[{i}]") for i in range(n)])
    c = np.array([Variable(f"{name}.c[{i}]") for i in range(n)])
    state = np.concatenate([u, c])
    context.SetContinuousState([Expression(x) for x in state])

    def as_expressions(values, size):
        values = np.atleast_1d(np.asarray(values, dtype=object))
        if values.shape != (size,):
            raise ValueError(f"ActivationDynamicsAsExpressions: expected {size} values, "
                             f"got {values.shape}")
        return np.array(
            [v if isinstance(v, Expression) else Expression(v) for v in values], dtype=object
        )

    system.get_activation_input_port().FixValue(context, as_expressions(activation, 1))
    system.get_child_goal_distance_input_port().FixValue(
        context, as_expressions(child_goal_distance, n))
    system.get_child_responsibility_input_port().FixValue(
        context, as_expressions(child_responsibility, n))
    system.get_child_prediction_error_input_port().FixValue(
        context, as_expressions(child_prediction_error, n))
    system.get_predicted_cost_input_port().FixValue(context, as_expressions(predicted_cost, 1))
    with np.errstate(all="ignore"):
        derivatives = system.EvalTimeDerivatives(context).CopyToVector()
        outputs = {
            system.get_output_port(i).get_name(): system.get_output_port(i).Eval(context)
            for i in range(system.num_output_ports())
        }
    return ActivationDynamicsExpressions(state=state, derivatives=derivatives, outputs=outputs)

__all__ = [
    "AGGREGATIONS",
    "ActivationDynamics",
    "ActivationDynamicsAsExpressions",
    "ActivationDynamicsExpressions",
    "ActivationDynamicsParams",
    "ActivationDynamics_",
    "STIMULUS_TERM_NAMES",
]
