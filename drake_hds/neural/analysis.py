"""Fixed points, stability and bifurcations of the activation dynamics, with Drake's tools.

Single neuron (paper Eq. 3-4, Fig. 2):

- :func:`neuron_fixed_points`: every fixed point for a given stimulus, with its stability from
  the eigenvalue of the linearisation, obtained by autodiff of the scalar-converted
  :class:`~drake_hds.neural.ActivationDynamics`.
- :func:`bifurcation_stimuli`: the saddle-node stimuli, solved as a MathematicalProgram
  (``F = 0`` and ``dF/du = 0``); :func:`bifurcation_stimuli_by_scan` is the dense-scan
  cross-check.
- :func:`responsibility_threshold`: the responsibility above which a resting neuron switches on
  for given ``a_AD``, ``w_e`` and ``w_r`` (paper Section III-A, "r > 0.5").

Network (any N):

- :func:`network_fixed_points`: multi-start Newton on the time derivatives of an
  ActivationDynamics with its inputs fixed in a context, residual filtering, a bounding box on
  ``u``, and stability from the eigenvalues of Drake's ``Linearize``.
- :func:`polish_fixed_point` and :func:`classify_fixed_point`: the same Newton and
  classification from one state (e.g. where a simulation of the network came to rest).

The stage walk of a sequence skill and its transition margins are in
:mod:`drake_hds.skills.analysis`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.solvers import MathematicalProgram, Solve
from pydrake.systems.primitives import Linearize

from drake_hds.neural.activation_dynamics import ActivationDynamics, ActivationDynamicsParams
from drake_hds.neural.neuron import neuron_rate, neuron_rate_derivative

_NETWORK_DEFAULTS = ActivationDynamicsParams()


@dataclass(frozen=True)
class NeuronParams:
    """Parameters of one neuron (paper Eq. 3-4), with the defaults of
    :class:`ActivationDynamicsParams` (the paper's Section IV values); :meth:`of` gives one
    neuron of a network."""

    h: float = _NETWORK_DEFAULTS.h
    w0: float = _NETWORK_DEFAULTS.w0
    beta: float = _NETWORK_DEFAULTS.beta
    kappa: float = _NETWORK_DEFAULTS.kappa
    tau: float = _NETWORK_DEFAULTS.tau[0]

    @classmethod
    def of(cls, params: ActivationDynamicsParams, i: int = 0) -> NeuronParams:
        """Neuron ``i`` of the network ``params`` (its own tau, or the shared one)."""
        tau = params.tau[i] if len(params.tau) > 1 else params.tau[0]
        return cls(h=params.h, w0=params.w0, beta=params.beta, kappa=params.kappa, tau=tau)

    def __post_init__(self):
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                value
            ):
                raise ValueError(f"NeuronParams.{name}: expected a finite number, got {value!r}")
        if self.beta <= 0:
            raise ValueError(f"NeuronParams.beta: expected beta > 0, got {self.beta}")
        if self.kappa < 0:
            raise ValueError(f"NeuronParams.kappa: expected kappa >= 0, got {self.kappa}")
        if self.tau <= 0:
            raise ValueError(f"NeuronParams.tau: expected tau > 0 s, got {self.tau}")
        if self.h >= 0:
            raise ValueError(f"NeuronParams.h: expected a resting level h < 0, got {self.h}")

    def rate(self, u, s):
        """tau du/dt for stimulus s (any scalar type)."""
        return neuron_rate(u, s, h=self.h, w0=self.w0, beta=self.beta, kappa=self.kappa)

    def rate_derivative(self, u):
        """d(tau du/dt)/du (any scalar type)."""
        return neuron_rate_derivative(u, w0=self.w0, beta=self.beta, kappa=self.kappa)


@dataclass(frozen=True)
class FixedPoint:
    """A fixed point of one neuron: potential ``u``, eigenvalue of du/dt in 1/s, stability."""

    u: float
    stable: bool
    eigenvalue: float


def neuron_system(neuron: NeuronParams) -> ActivationDynamics:
    """A one-neuron ActivationDynamics whose stimulus is its child's goal distance.

    W_g = 1 and every other stimulus weight 0, so ``s = g``: the stimulus is set by fixing the
    child's signals to (s, 1, 0) (any real value, not only [0, 1]; see :func:`fix_inputs`).
    """
    system = ActivationDynamics(
        ActivationDynamicsParams(
            children=["neuron"],
            W_i=[[neuron.w0]],
            W_g=[[1.0]],
            tau=[neuron.tau],
            h=neuron.h,
            w0=neuron.w0,
            beta=neuron.beta,
            kappa=neuron.kappa,
            w_e=0.0,
            w_r=0.0,
            w_p=0.0,
            w_c=0.0,
        )
    )
    system.set_name("neuron")
    return system


def fix_inputs(system: ActivationDynamics, context, *, a_AD, g, r, p, C=0.0) -> None:
    """Fixes every input of ``system`` in ``context``: every parent's activation to a_AD
    (the activation is their OR), the children's (g, r, p) (each broadcast to length N) and
    the predicted cost C."""
    n = system.num_neurons
    for k, parent in enumerate(system.parents):
        value = np.zeros(parent.size)
        value[parent.index] = float(a_AD) if k == 0 else 0.0
        system.get_activation_input_port(k).FixValue(context, value)
    grp = np.stack([np.broadcast_to(v, n) for v in (g, r, p)], axis=1).astype(float)
    for i in range(n):
        system.get_child_signals_input_port(i).FixValue(context, grp[i])
    system.get_predicted_cost_input_port().FixValue(context, [float(C)])


def fixed_inputs(system: ActivationDynamics, context) -> dict:
    """The inputs fixed in ``context``: a_AD (the activation), g, r, p (N each) and C."""
    grp = np.array([system.get_child_signals_input_port(i).Eval(context)
                    for i in range(system.num_neurons)])
    return dict(
        a_AD=float(system.GetOutputPort("activation").Eval(context)[0]),
        g=grp[:, 0], r=grp[:, 1], p=grp[:, 2],
        C=float(system.get_predicted_cost_input_port().Eval(context)[0]),
    )


class _StateJacobian:
    """Time derivatives of a system and their Jacobian w.r.t. the continuous state, by autodiff
    of the scalar-converted system (inputs copied from the float context once)."""

    def __init__(self, system, context):
        self._system = system
        self._context = context
        self._ad_system = system.ToAutoDiffXd()
        self._ad_context = self._ad_system.CreateDefaultContext()
        self._ad_system.FixInputPortsFrom(system, context, self._ad_context)
        self._ad_context.SetTime(context.get_time())

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._ad_context.SetContinuousState(InitializeAutoDiff(x))
        xdot = self._ad_system.EvalTimeDerivatives(self._ad_context).CopyToVector()
        values = np.array([v.value() for v in xdot])
        return values, ExtractGradient(xdot)


def neuron_fixed_points(
    neuron: NeuronParams, s: float, *, num_grid: int = 20001
) -> list[FixedPoint]:
    """All fixed points of one neuron under a constant stimulus ``s``, lowest first.

    Roots of ``F(u) = -u - kappa u^3 + h + w0 f(u) + s`` are bracketed on a dense grid over the
    interval that must contain them (``u + kappa u^3 = h + s + w0 f(u)`` with ``0 < f < 1``)
    and polished by safeguarded Newton steps. Stability comes from the eigenvalue of du/dt,
    taken by autodiff of the converted one-neuron system (:func:`neuron_system`).

    A double root exactly at a bifurcation stimulus may be reported once or not at all.
    """
    lo = min(neuron.h + s, neuron.h + s + neuron.w0) - 1.0
    hi = max(neuron.h + s, neuron.h + s + neuron.w0) + 1.0
    grid = np.linspace(lo, hi, num_grid)
    F = neuron.rate(grid, s)
    roots = []
    for k in np.flatnonzero(np.sign(F[:-1]) * np.sign(F[1:]) <= 0):
        if F[k] == 0.0 and k > 0 and roots and abs(roots[-1] - grid[k]) < 1e-12:
            continue
        roots.append(_polish_root(neuron, s, grid[k], grid[k + 1]))
    roots = sorted({round(u, 12): u for u in roots}.values())

    jacobian = _neuron_jacobian(neuron)
    points = []
    for u in roots:
        _, J = jacobian(np.array([u, 0.0]))
        lam = float(J[0, 0])
        points.append(FixedPoint(u=float(u), stable=lam < 0.0, eigenvalue=lam))
    return points


@functools.lru_cache(maxsize=16)
def _neuron_jacobian(neuron: NeuronParams) -> _StateJacobian:
    # The stimulus is additive, so d(du/dt)/du does not depend on it: one system per neuron.
    system = neuron_system(neuron)
    context = system.CreateDefaultContext()
    fix_inputs(system, context, a_AD=0.0, g=0.0, r=1.0, p=0.0)
    return _StateJacobian(system, context)


def _polish_root(neuron: NeuronParams, s: float, a: float, b: float) -> float:
    """A root of F in the bracket [a, b]: Newton steps kept inside a shrinking bracket."""
    Fa = neuron.rate(a, s)
    if Fa == 0.0:
        return a
    u = 0.5 * (a + b)
    for _ in range(100):
        F = neuron.rate(u, s)
        if abs(F) < 1e-14:
            break
        if np.sign(F) == np.sign(Fa):
            a, Fa = u, F
        else:
            b = u
        dF = neuron.rate_derivative(u)
        step = u - F / dF if dF != 0 else None
        u = step if step is not None and a < step < b else 0.5 * (a + b)
        if b - a < 1e-15:
            break
    return float(u)


def _stimulus_at_critical_point(neuron: NeuronParams, u: float) -> float:
    """The stimulus s for which u is a fixed point: s = u + kappa u^3 - h - w0 f(u)."""
    return float(-neuron.rate(u, 0.0))


def bifurcation_stimuli(neuron: NeuronParams) -> list[float]:
    """The saddle-node bifurcation stimuli ``[s_lower, s_upper]``, by MathematicalProgram.

    Decision variables (u, s); constraints ``F(u, s) = 0`` and ``dF/du(u) = 0``, written with
    the symbolic neuron math and solved by Drake's default nonlinear solver from one initial
    guess per fold. At ``s_lower`` the upper (active) fixed point vanishes, so a neuron that is
    on switches off for stimuli below it; at ``s_upper`` the lower (resting) fixed point
    vanishes, so a resting neuron switches on above it.

    Returns an empty list when the neuron is monostable (no fold exists).

    Raises:
        RuntimeError: if the solver fails at a fold that the scan says exists.
    """
    guesses = _critical_points_by_scan(neuron)
    if len(guesses) < 2:
        return []
    solutions = []
    for u0 in guesses:
        prog = MathematicalProgram()
        u, s = prog.NewContinuousVariables(2, "x")
        prog.AddConstraint(neuron.rate(u, s) == 0.0)
        prog.AddConstraint(neuron.rate_derivative(u) == 0.0)
        prog.SetInitialGuess(u, u0)
        prog.SetInitialGuess(s, _stimulus_at_critical_point(neuron, u0))
        result = Solve(prog)
        if not result.is_success():
            raise RuntimeError(
                f"bifurcation_stimuli: {result.get_solver_id().name()} failed near u = {u0:.4f} "
                f"({result.get_solution_result()})"
            )
        solutions.append(float(result.GetSolution(s)))
    return sorted(solutions)


def _critical_points_by_scan(neuron: NeuronParams, num_grid: int = 400001) -> list[float]:
    """Local extrema of u -> F(u, 0) on a dense grid (candidate folds), sorted by u."""
    span = abs(neuron.h) + abs(neuron.w0) + 2.0
    grid = np.linspace(-span, span, num_grid)
    G = neuron.rate(grid, 0.0)
    interior = np.flatnonzero(
        ((G[1:-1] > G[:-2]) & (G[1:-1] >= G[2:])) | ((G[1:-1] < G[:-2]) & (G[1:-1] <= G[2:]))
    )
    return [float(grid[k + 1]) for k in interior]


def bifurcation_stimuli_by_scan(neuron: NeuronParams, num_grid: int = 400001) -> list[float]:
    """The bifurcation stimuli from a dense scan, independent of the MathematicalProgram.

    The fixed points under stimulus s are the zeros of ``G(u) + s`` with
    ``G(u) = F(u, 0)``; their number changes where ``-s`` passes a local extremum of G. The
    extrema are read off G on a uniform grid (no derivatives), so the result is accurate to
    O(grid spacing^2).
    """
    extrema = _critical_points_by_scan(neuron, num_grid)
    if len(extrema) < 2:
        return []
    return sorted(_stimulus_at_critical_point(neuron, u) for u in extrema)


@dataclass(frozen=True)
class ResponsibilityThreshold:
    """The responsibility at which a resting neuron switches on, and whether it stays on.

    ``r`` solves ``w_e a_AD - w_r (1 - r) = s_upper``; a neuron with responsibility above it
    loses its resting fixed point. ``stays_on_at_zero`` is whether the stimulus with r = 0,
    ``w_e a_AD - w_r``, is above ``s_lower``, i.e. the active fixed point survives (hysteresis).
    """

    a_AD: float
    w_e: float
    w_r: float
    r: float
    stays_on_at_zero: bool


def responsibility_threshold(
    neuron: NeuronParams, *, a_AD: float = 1.0, w_e: float = 2.0, w_r: float = 2.0
) -> ResponsibilityThreshold:
    """The stimulus threshold implied by a weight setting, as a responsibility value.

    With only base excitation and responsibility acting, ``s = w_e a_AD - w_r (1 - r)``.

    Raises:
        ValueError: if ``w_r <= 0`` or the neuron is monostable.
    """
    if not w_r > 0:
        raise ValueError(f"responsibility_threshold: expected w_r > 0, got {w_r}")
    stimuli = bifurcation_stimuli(neuron)
    if not stimuli:
        raise ValueError("responsibility_threshold: the neuron is monostable (no bifurcation)")
    s_lower, s_upper = stimuli
    r = 1.0 - (w_e * a_AD - s_upper) / w_r
    return ResponsibilityThreshold(
        a_AD=a_AD, w_e=w_e, w_r=w_r, r=float(r), stays_on_at_zero=bool(w_e * a_AD - w_r > s_lower)
    )


@dataclass(frozen=True)
class NetworkFixedPoint:
    """A fixed point of an ActivationDynamics network.

    Attributes:
        x: the continuous state [u; c] (2N).
        eigenvalues: eigenvalues of the linearisation (Drake ``Linearize``), 1/s.
        stable: all eigenvalues have negative real part.
    """

    x: np.ndarray
    eigenvalues: np.ndarray
    stable: bool

    @property
    def u(self) -> np.ndarray:
        return self.x[: len(self.x) // 2]


def _default_box(system: ActivationDynamics, context) -> tuple[float, float]:
    """A box that contains every fixed point's potentials, from bounds on the stimulus."""
    v = system._valid
    p = system.params
    inputs = fixed_inputs(system, context)
    a, g, r = abs(inputs["a_AD"]), np.abs(inputs["g"]), inputs["r"]
    e, C = np.abs(inputs["p"]), abs(inputs["C"])
    s_max = (
        p.w_e * a
        + np.abs(v.W_i_offdiag).sum(axis=1).max()
        + (np.abs(v.W_g) @ g).max()
        + p.w_r * np.abs(1.0 - r).max()
        + p.w_p * e.max()
        + p.w_c * C
    )
    return p.h - abs(p.w0) - s_max - 1.0, p.h + abs(p.w0) + s_max + 1.0


def network_fixed_points(
    system: ActivationDynamics,
    context,
    *,
    box: tuple[float, float] | None = None,
    num_starts: int = 200,
    seed: int = 0,
    residual_tolerance: float = 1e-10,
    distinct_tolerance: float = 1e-6,
) -> list[NetworkFixedPoint]:
    """Fixed points of an ActivationDynamics network at the inputs fixed in ``context``.

    Multi-start damped Newton on ``xdot(x) = 0`` (Jacobian by autodiff of the converted
    system) from ``num_starts`` potentials drawn uniformly in ``box`` (seeded), plus the
    all-resting and all-active corners. A solution is kept when ``|xdot|_inf`` is below
    ``residual_tolerance`` and its potentials lie in ``box``; solutions closer than
    ``distinct_tolerance`` are merged. Each is classified by the eigenvalues of Drake's
    ``Linearize`` at that state.

    Args:
        system: the network; every input must be fixed in ``context`` (see :func:`fix_inputs`).
        context: a context of ``system`` that holds the inputs (its state is not changed).
        box: bounds (low, high) on every potential; by default one derived from the largest
            stimulus the fixed inputs allow.

    Returns:
        The fixed points, sorted lexicographically by potentials.
    """
    n = system.num_neurons
    if box is None:
        box = _default_box(system, context)
    lo, hi = box
    jacobian = _StateJacobian(system, context)
    p = system.params
    rng = np.random.default_rng(seed)
    starts = [np.full(n, p.h), np.full(n, p.h + p.w0)]
    starts += list(rng.uniform(lo, hi, size=(num_starts, n)))
    found: list[np.ndarray] = []
    for u0 in starts:
        x = np.concatenate([u0, np.zeros(n)])
        x = _newton(jacobian, x, residual_tolerance)
        if x is None or np.any(x[:n] < lo) or np.any(x[:n] > hi):
            continue
        if all(np.max(np.abs(x - y)) > distinct_tolerance for y in found):
            found.append(x)
    found.sort(key=lambda x: tuple(np.round(x[:n], 8)))

    return [classify_fixed_point(system, context, x) for x in found]


def classify_fixed_point(
    system: ActivationDynamics, context, x: np.ndarray
) -> NetworkFixedPoint:
    """The fixed point ``x`` of ``system`` under the inputs of ``context``, classified by the
    eigenvalues of Drake's ``Linearize`` there (``x`` must be one to 1e-6)."""
    work = context.Clone()
    work.SetContinuousState(x)
    linear = Linearize(
        system,
        work,
        input_port_index=system.get_activation_input_port().get_index(),
        output_port_index=system.GetOutputPort("child_activation").get_index(),
        equilibrium_check_tolerance=1e-6,
    )
    eig = np.linalg.eigvals(linear.A())
    return NetworkFixedPoint(x=np.array(x, dtype=float), eigenvalues=eig,
                             stable=bool(np.all(eig.real < 0)))


def polish_fixed_point(
    system: ActivationDynamics, context, x0, *, residual_tolerance: float = 1e-10
) -> NetworkFixedPoint | None:
    """The fixed point of ``system`` nearest ``x0`` under the inputs fixed in ``context``.

    Damped Newton from ``x0`` (Jacobian by autodiff of the converted system, as in
    :func:`network_fixed_points`), then classified by the eigenvalues of Drake's
    ``Linearize``. Use it to make exact, and classify, a state that a simulation of the
    network has brought close to rest.

    Returns:
        The fixed point, or None if Newton does not converge from ``x0``.
    """
    x = _newton(_StateJacobian(system, context), np.array(x0, dtype=float), residual_tolerance)
    return None if x is None else classify_fixed_point(system, context, x)


def _newton(jacobian: _StateJacobian, x: np.ndarray, tol: float, max_iter: int = 100):
    f, J = jacobian(x)
    for _ in range(max_iter):
        if np.max(np.abs(f)) < tol:
            return x
        try:
            dx = np.linalg.solve(J, -f)
        except np.linalg.LinAlgError:
            dx = np.linalg.lstsq(J, -f, rcond=None)[0]
        # Backtracking on the residual norm keeps the iteration from jumping between basins.
        step, norm = 1.0, np.linalg.norm(f)
        while step > 1e-6:
            x_new = x + step * dx
            f_new, J_new = jacobian(x_new)
            if np.all(np.isfinite(f_new)) and np.linalg.norm(f_new) < norm:
                break
            step *= 0.5
        else:
            return None
        x, f, J = x_new, f_new, J_new
    return x if np.max(np.abs(f)) < tol else None
