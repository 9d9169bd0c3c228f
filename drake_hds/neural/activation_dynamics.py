"""The activation dynamics (AD): a recurrent network of bistable neurons (paper Eq. 3-12)."""


import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

import drake_hds.neural.kernels as kernels
from drake_hds import kernel as km
from drake_hds.errors import SimulationDivergedError
from drake_hds.instrument import callback
from drake_hds.interface import (
    SIGNALS,
    ActivationInput,
    ActivationInputs,
    check_activation_inputs,
    state_vector,
)
from drake_hds.neural.neuron import STIMULUS_TERM_NAMES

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


def _check_time_step(where: str, time_step) -> float:
    if isinstance(time_step, bool) or not isinstance(time_step, (int, float)) or not (
        math.isfinite(time_step) and time_step >= 0
    ):
        raise ValueError(f"{where}.time_step: expected a step >= 0 s (0: continuous), "
                         f"got {time_step!r}")
    return float(time_step)


@TemplateSystem.define("ActivationDynamics_")
def ActivationDynamics_(T):
    class Impl(LeafSystem_[T]):
        """A recurrent network of N bistable neurons that activates N children (paper Eq. 3-12).

        Each neuron i has a potential u_i and a cost inhibition c_i (state ``[u; c]``)::

            tau_i du_i/dt = -u_i - kappa u_i^3 + h + w0 f(u_i) + s_i            (Eq. 3, 12)
            f(u) = 1 / (1 + exp(-beta u))                                        (Eq. 4)
            s_i = w_e a + sum_{k!=i} W_i[i,k] f(u_k) + sum_j W_g[i,j] g_j
                  - w_r (1 - r_i) - w_p p_i - w_c c_i                            (Eq. 5-10)
            dc_i/dt = max(f(u_i) C - c_i, 0) / cost_rise_time - c_i / cost_decay_time  (Eq. 11)

        (:mod:`drake_hds.neural.kernels` holds these equations, compiled for float and run as
        written for AutoDiffXd and Expression.) The last line is the continuous-time form of
        Eq. 11: while the target f(u_i) C is above c_i, c_i rises to it quickly; otherwise c_i
        decays exponentially with time constant ``cost_decay_time`` (a per-step decay factor
        alpha at step dt is ``cost_decay_time = -dt / ln(alpha)``), which sustains the
        inhibition after C drops. Under a constant target the rise and decay balance at
        ``c = f(u) C decay / (decay + rise)``, within 1% of the target for the defaults.

        **Time.** With ``time_step`` 0 the state is continuous and the system's derivatives
        are the equations above, for any integrator, ``Linearize`` and the fixed-point
        analysis. With ``time_step`` h > 0 (like a discrete MultibodyPlant) the state is
        discrete and advances by one exponential-Euler step of h at every multiple of h: each
        u_i with its leak 1/tau_i and each c_i with the decay of its branch of Eq. 11 taken
        exactly, the rest of the rates explicit
        (:func:`~drake_hds.interface.exponential_step_factor`). As h -> 0 this is explicit
        Euler; unlike it, it stays accurate at a look-ahead's 20 ms step against the 10 ms
        cost rise. The update also computes ``child_activation`` at the new state and holds
        it in a second group of discrete state that the port shows, so that the children
        read it with no callback: ungated it is f(u) of the state exactly; gated, it uses
        the activation of the step before, one step (1 ms with the plant) behind the
        neurons' tau of about 100 ms. It starts at rest (f(h), gated 0);
        :meth:`UpdateHeldOutputs` recomputes it after :meth:`SetStateVector`. ``signals``
        is computed from the state and the children's signals when read, so that it is
        right from the start, before any update (a held value would need the children's
        first).

        **Activation.** a is the probabilistic OR of the parents' activations
        (:func:`~drake_hds.interface.activation_or`); each parent's is read from its input
        port as :class:`~drake_hds.interface.ActivationInput` says (by default one input
        ``activation`` of size 1).

        **Outputs.** ``child_activation`` is what the children get: f(u_i) (the paper's), or
        with ``gate_children`` a f(u_i), so that the children of a skill that is switched
        off are off with it, whatever their neurons' state (a neuron on its upper branch is
        self-sustained: with h = -1.8 and w0 = 3.6 it is bistable at s = 0, and losing w_e a
        does not take it below the lower fold). It depends on the state only (gated: and on
        the activation inputs, which come from the parent's state), so wiring the children's
        signals back is no algebraic loop. ``signals`` is (g, r, p) as the parent sees them,
        with the same meaning as an MP's (each in [0, 1]); it depends on the state and the
        children's signals, never on the activation:

        - ``aggregation = "sequence"``: g is the goal distance of the last child (the sequence
          has reached its goal when its final primitive has); r is the smallest child
          responsibility (every step of the sequence must be feasible); p is the largest
          prediction error of a child that is active or has lost its responsibility,
          max_i max(f(u_i), 1 - r_i) p_i.
        - ``aggregation = "competition"``: g is the activation-weighted mean of the children's
          goal distances; r is the largest child responsibility (some option is feasible); p
          as above.

        Why 1 - r_i as well as f(u_i): the event that makes a child's prediction error rise
        often takes away its responsibility too (the book that falls during Frontal's reach
        is no longer upright, so Pre-Grasp is no longer responsible). The child's own w_r
        then switches it off within about tau, while the parent's w_p needs p for about as
        long to inhibit this AD; weighted by f(u_i) alone, the error would vanish with the
        child and the AD would stay on with no child running.

        .. pydrake_system::

            name: ActivationDynamics
            input_ports:
            - activation (one per parent, see ActivationInput)
            - <child>.signals (one per child)
            - predicted_cost (optional, 0 when unconnected)
            output_ports:
            - child_activation
            - signals
            - activation
            - potential
            - cost_inhibition
            - stimulus
            - stimulus_terms
            - state

        Port sizes: ``<child>.signals`` and ``signals`` 3 (g, r, p); ``predicted_cost`` and
        ``activation`` 1; ``stimulus_terms`` 6 N, term-major in the order of
        :data:`STIMULUS_TERM_NAMES`; ``state`` 2 N ([u; c]); all others N. Nothing in the
        hierarchy reads ``activation``, ``potential``, ``cost_inhibition``, ``stimulus`` and
        ``stimulus_terms`` but the loggers.
        """

        def _construct(self, params: ActivationDynamicsParams, *,
                       parents: Sequence[ActivationInput] | None = None,
                       time_step: float = 0.0, converter=None):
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
            self._parents = check_activation_inputs(
                "ActivationDynamics.parents", parents if parents is not None
                else [ActivationInput()])
            self._time_step = _check_time_step("ActivationDynamics", time_step)
            n = valid.n
            self._n = n
            p = self._params
            self._is_float = T is float
            # Kernel data: float arrays for the compiled kernels, object arrays of Python
            # floats for the generic ones.
            as_data = (lambda a: np.ascontiguousarray(a, dtype=float)) if self._is_float else (
                lambda a: np.asarray(a, dtype=float).astype(object))
            self._W_i, self._W_g = as_data(valid.W_i), as_data(valid.W_g)
            self._inv_tau = as_data(1.0 / valid.tau)
            self._k = as_data([p.h, p.beta, p.kappa, p.w_e, p.w_r, p.w_p, p.w_c,
                               1.0 / p.cost_rise_time, 1.0 / p.cost_decay_time])
            self._aggregation = (kernels.SEQUENCE if p.aggregation == "sequence"
                                 else kernels.COMPETITION)
            self._gate = bool(p.gate_children)
            self._rates = km.for_scalar(kernels.rates, T)
            self._child_activations = km.for_scalar(kernels.child_activations, T)
            self._signals = km.for_scalar(kernels.signals, T)
            self._stimulus_terms = km.for_scalar(kernels.stimulus_terms, T)
            self._update_kernel = km.for_scalar(kernels.update, T)

            initial = np.concatenate([np.full(n, p.h), np.zeros(n)])
            if self._time_step > 0:
                # The state, then the held child activation (at rest: f(h), gated 0).
                self._state_index = self.DeclareDiscreteState(BasicVector_[T](initial))
                child = np.zeros(n)
                kernels.child_activations(initial[:n], p.beta, self._gate, 0.0, child)
                self._child_index = self.DeclareDiscreteState(BasicVector_[T](child))
                self.DeclarePeriodicDiscreteUpdateEvent(
                    period_sec=self._time_step, offset_sec=0.0,
                    update=callback(self, "update", self._update))
                state = {self.xd_ticket()}
            else:
                self._state_index = None
                self.DeclareContinuousState(BasicVector_[T](initial))
                self._calc_derivatives = callback(self, "derivatives", self._derivatives)
                state = {self.xc_ticket()}

            self._activations = ActivationInputs(self, self._parents, is_float=self._is_float)
            self._activation_ports = self._activations.ports
            self._child_ports = [
                self.DeclareVectorInputPort(f"{child}.signals", 3) for child in p.children
            ]
            # Scratch of the kernels: float arrays, reused (object arrays are made per call).
            if self._is_float:
                self._grp = np.zeros((n, 3))
                self._work = [np.zeros(n) for _ in range(3)]
            self._predicted_cost = self.DeclareVectorInputPort("predicted_cost", 1)
            activation = {port.ticket() for port in self._activation_ports}
            children = {port.ticket() for port in self._child_ports}
            everything = state | activation | children | {self._predicted_cost.ticket()}

            def output(name, size, calc, prerequisites):
                return self.DeclareVectorOutputPort(
                    name, size, callback(self, name, calc), prerequisites_of_calc=prerequisites)

            if self._time_step > 0:
                self._child_activation = self.DeclareStateOutputPort(
                    "child_activation", self._child_index)
            else:
                self._child_activation = output(
                    "child_activation", n, self._calc_child_activation,
                    state | activation if self._gate else state)
            self._signals_port = output("signals", 3, self._calc_signals, state | children)
            output("activation", 1, self._calc_activation, activation)
            output("potential", n, lambda context, out: out.SetFromVector(
                self._state(context)[:n]), state)
            output("cost_inhibition", n, lambda context, out: out.SetFromVector(
                self._state(context)[n:]), state)
            output("stimulus", n, self._calc_stimulus, everything)
            output("stimulus_terms", 6 * n, self._calc_stimulus_terms, everything)
            if self._time_step > 0:
                self._state_port = self.DeclareStateOutputPort("state", self._state_index)
            else:
                self._state_port = output(
                    "state", 2 * n, lambda context, out: out.SetFromVector(
                        self._state(context)), state)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._params, parents=other._parents,
                            time_step=other._time_step, converter=converter)

        # --- accessors ------------------------------------------------------------------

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

        @property
        def time_step(self) -> float:
            """0 (continuous state) or the period of the discrete update [s]."""
            return self._time_step

        @property
        def parents(self) -> tuple[ActivationInput, ...]:
            return self._parents

        def get_activation_input_port(self, k: int = 0):
            """The k-th parent's activation input (the only one, by default)."""
            return self._activation_ports[k]

        def get_child_signals_input_port(self, child: int | str):
            """The (g, r, p) input of a child, by neuron index or name."""
            if isinstance(child, str):
                child = self._params.children.index(child)
            return self._child_ports[child]

        def get_predicted_cost_input_port(self):
            return self._predicted_cost

        def get_child_activation_output_port(self):
            return self._child_activation

        def get_signals_output_port(self):
            return self._signals_port

        def get_state_output_port(self):
            return self._state_port

        def GetStateVector(self, context) -> np.ndarray:
            """[u; c] in ``context`` (this system's own)."""
            return np.array(self._state(context))

        def SetStateVector(self, context, x) -> None:
            """Sets [u; c] in ``context`` (this system's own). With a time step the held
            outputs stay as they are until the next update or :meth:`UpdateHeldOutputs`."""
            if self._state_index is None:
                context.SetContinuousState(x)
            else:
                context.SetDiscreteState(self._state_index, x)

        def UpdateHeldOutputs(self, context) -> None:
            """With a time step: sets the held ``child_activation`` to its value at the
            state in ``context`` (this system's own), with the activation as it is (what an
            update computes at the state it makes). Without: nothing to do."""
            if self._state_index is None:
                return
            values = self.AllocateDiscreteVariables()
            self._advance(context, values, 0.0)
            context.SetDiscreteState(self._child_index,
                                     values.get_vector(self._child_index).CopyToVector())

        # --- evaluation -----------------------------------------------------------------

        def _state(self, context):
            return state_vector(context, self._state_index, is_float=self._is_float)

        def _activation(self, context):
            return self._activations(context)

        def _children(self, context) -> np.ndarray:
            """The children's (g, r, p), (N, 3)."""
            if not self._is_float:
                return np.array([port.Eval(context) for port in self._child_ports])
            grp = self._grp
            for i, port in enumerate(self._child_ports):
                grp[i] = port.Eval(context)
            return grp

        def _cost(self, context):
            port = self._predicted_cost
            return port.Eval(context)[0] if port.HasValue(context) else 0.0

        def _scratch(self, count: int = 1):
            return [km.scalar_array(T, self._n) for _ in range(count)]

        def _check(self, context, x, what: str) -> None:
            if self._is_float and not np.isfinite(x).all():
                raise SimulationDivergedError(
                    f"t = {context.get_time():.6g} s: non-finite {what} in activation "
                    f"dynamics '{self.get_name()}' (check its inputs: activation, its "
                    f"children's g, r, p, predicted_cost)"
                )

        def _derivatives(self, context, derivatives):
            n = self._n
            x = self._state(context)
            o, du, dc = self._scratch(3)
            self._rates(x[:n], x[n:], self._activation(context), self._children(context),
                        self._cost(context), self._W_i, self._W_g, self._inv_tau, self._k,
                        o, du, dc)
            xdot = np.concatenate([du, dc])
            self._check(context, xdot, "time derivative")
            derivatives.get_mutable_vector().SetFromVector(xdot)

        def DoCalcTimeDerivatives(self, context, derivatives):
            # A Diagram asks every subsystem, also one whose state is discrete.
            if self._state_index is None:
                self._calc_derivatives(context, derivatives)

        def _update(self, context, discrete_state):
            self._advance(context, discrete_state, self._time_step)

        def _advance(self, context, discrete_state, dt: float) -> None:
            """The next state (``dt`` 0: the state as it is) and the held child activation
            at it into ``discrete_state``."""
            n = self._n
            x = self._state(context)
            groups = (self._state_index, self._child_index)
            if self._is_float:
                x_next, child = (discrete_state.get_mutable_value(i) for i in groups)
                work = self._work
            else:
                x_next, child = km.scalar_array(T, 2 * n), km.scalar_array(T, n)
                work = self._scratch(3)
            finite = self._update_kernel(
                x[:n], x[n:], self._activation(context), self._children(context),
                self._cost(context), self._W_i, self._W_g, self._inv_tau, self._k, dt,
                self._gate, *work, x_next, child)
            if not finite:
                self._check(context, x_next, "state update")
            if not self._is_float:
                for index, value in zip(groups, (x_next, child), strict=True):
                    discrete_state.set_value(index, value)

        def _output(self, output, size: int):
            """The port's vector in place (float), or an object array to copy in."""
            return output.get_mutable_value() if self._is_float else km.scalar_array(T, size)

        def _calc_child_activation(self, context, output):
            x = self._state(context)
            a = self._activation(context) if self._gate else 1.0
            out = self._output(output, self._n)
            self._child_activations(x[: self._n], self._params.beta, self._gate, a, out)
            if not self._is_float:
                output.SetFromVector(out)

        def _calc_signals(self, context, output):
            out = self._output(output, 3)
            self._signals(self._state(context)[: self._n], self._children(context),
                          self._params.beta, self._aggregation, out)
            if not self._is_float:
                output.SetFromVector(out)

        def _calc_activation(self, context, output):
            output.SetFromVector([self._activation(context)])

        def _terms(self, context):
            n = self._n
            x = self._state(context)
            terms = km.scalar_array(T, (6, n))
            self._stimulus_terms(x[:n], x[n:], self._activation(context),
                                 self._children(context), self._W_i, self._W_g, self._k,
                                 km.scalar_array(T, n), terms)
            return terms

        def _calc_stimulus(self, context, output):
            terms = self._terms(context)
            # numpy's object-array reductions report spurious floating-point flags that
            # Drake's symbolic code leaves set.
            with np.errstate(all="ignore"):
                output.SetFromVector(terms.sum(axis=0))

        def _calc_stimulus_terms(self, context, output):
            output.SetFromVector(self._terms(context).reshape(-1))

    return Impl


#: The float instantiation of :func:`ActivationDynamics_`.
ActivationDynamics = ActivationDynamics_[None]


__all__ = [
    "AGGREGATIONS",
    "ActivationDynamics",
    "ActivationDynamicsParams",
    "ActivationDynamics_",
    "STIMULUS_TERM_NAMES",
    "SIGNALS",
]
