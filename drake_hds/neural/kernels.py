"""The equations of the activation dynamics (paper Eq. 3-12) as kernels.

Compiled for float, run as written for AutoDiffXd and Expression (:mod:`drake_hds.kernel`).
Signs follow the project's reading of the paper: the weight matrices carry their own sign and
enter with a plus; responsibility, prediction error and predicted cost inhibit with positive
weights; the diagonal of W_i is the self-excitation w0, counted once::

    tau_i du_i/dt = -u_i - kappa u_i^3 + h + sum_k W_i[i, k] f(u_k) + s_i        (Eq. 3, 12)
    s_i = w_e a + sum_j W_g[i, j] g_j - w_r (1 - r_i) - w_p p_i - w_c c_i        (Eq. 5-10)
    dc_i/dt = max(f(u_i) C - c_i, 0) / cost_rise_time - c_i / cost_decay_time    (Eq. 11)

with f(u) = 1 / (1 + exp(-beta u)) (Eq. 4), evaluated as (1 + tanh(beta u / 2)) / 2. ``grp``
is the (N, 3) array of the children's (g, r, p). The parameter array ``k`` of every kernel holds
the scalars [h, beta, kappa, w_e, w_r, w_p, w_c, 1/cost_rise_time, 1/cost_decay_time] (see
:data:`SCALARS`).
"""

from __future__ import annotations

from drake_hds import kernel as km
from drake_hds.interface import exponential_step_factor
from drake_hds.kernel import kernel

#: The scalars of the parameter array of these kernels, in order.
SCALARS = ("h", "beta", "kappa", "w_e", "w_r", "w_p", "w_c", "inv_rise", "inv_decay")

#: Aggregation codes of :func:`signals`.
SEQUENCE, COMPETITION = 0, 1


@kernel
def sigmoid(u, beta):
    """f(u) = 1 / (1 + exp(-beta u)) (Eq. 4), as (1 + tanh(beta u / 2)) / 2."""
    return 0.5 + 0.5 * km.tanh(0.5 * beta * u)


@kernel
def outputs(u, beta, o):
    """o_i = f(u_i)."""
    for i in range(u.shape[0]):
        o[i] = sigmoid(u[i], beta)


@kernel
def stimulus_terms(u, c, a, grp, W_i, W_g, k, o, terms):
    """The six stimulus terms of Eq. 5-10 (rows of ``terms``, (6, N)): base excitation,
    recurrent (off-diagonal W_i f(u)), goal distance, responsibility, prediction error and
    predicted cost, each signed as it enters s. ``o`` is scratch (N) for f(u)."""
    n = u.shape[0]
    beta, w_e, w_r, w_p, w_c = k[1], k[3], k[4], k[5], k[6]
    outputs(u, beta, o)
    for i in range(n):
        recurrent = 0.0 * o[i]
        goal = 0.0 * o[i]
        for j in range(n):
            if j != i:
                recurrent = recurrent + W_i[i, j] * o[j]
            goal = goal + W_g[i, j] * grp[j, 0]
        terms[0, i] = w_e * a
        terms[1, i] = recurrent
        terms[2, i] = goal
        terms[3, i] = -w_r * (1.0 - grp[i, 1])
        terms[4, i] = -w_p * grp[i, 2]
        terms[5, i] = -w_c * c[i]


@kernel
def rates(u, c, a, grp, C, W_i, W_g, inv_tau, k, o, du, dc):
    """du/dt and dc/dt (each N) of Eq. 3-12 and the continuous Eq. 11. ``o`` is scratch (N),
    left holding f(u)."""
    n = u.shape[0]
    h, beta, kappa = k[0], k[1], k[2]
    w_e, w_r, w_p, w_c, inv_rise, inv_decay = k[3], k[4], k[5], k[6], k[7], k[8]
    outputs(u, beta, o)
    base = h - w_r + w_e * a
    for i in range(n):
        s = base + w_r * grp[i, 1] - w_p * grp[i, 2] - w_c * c[i]
        for j in range(n):
            s = s + W_i[i, j] * o[j] + W_g[i, j] * grp[j, 0]
        ui = u[i]
        du[i] = (s - ui - kappa * ui * ui * ui) * inv_tau[i]
        dc[i] = km.maximum(o[i] * C - c[i], 0.0) * inv_rise - c[i] * inv_decay


@kernel
def step(u, c, a, grp, C, W_i, W_g, inv_tau, k, dt, o, du, dc, u_next, c_next):
    """The state after one exponential-Euler step of ``dt``: each u_i with its leak 1/tau_i
    (:func:`~drake_hds.interface.exponential_step_factor`), each c_i with the decay of its
    branch of Eq. 11 (1/rise + 1/decay while c_i rises to f(u_i) C, 1/decay otherwise); the
    rest of the rates explicit. ``o``, ``du``, ``dc`` are scratch (N each). Returns whether
    every value is finite (always True for a symbolic scalar type)."""
    rates(u, c, a, grp, C, W_i, W_g, inv_tau, k, o, du, dc)
    inv_rise, inv_decay = k[7], k[8]
    finite = True
    for i in range(u.shape[0]):
        u_next[i] = u[i] + exponential_step_factor(inv_tau[i], dt) * du[i]
        decay = km.where(o[i] * C > c[i], inv_rise + inv_decay, inv_decay)
        c_next[i] = c[i] + exponential_step_factor(decay, dt) * dc[i]
        if not (km.isfinite(u_next[i]) and km.isfinite(c_next[i])):
            finite = False
    return finite


@kernel
def child_activations(u, beta, gate, a, out):
    """What the children get: f(u_i), or a f(u_i) for a skill that gates them."""
    for i in range(u.shape[0]):
        o = sigmoid(u[i], beta)
        out[i] = a * o if gate else o


@kernel
def signals(u, grp, beta, aggregation, out):
    """The (g, r, p) that the AD reports to its parent (see
    :class:`~drake_hds.neural.ActivationDynamics`): for a sequence the last child's g and the
    smallest r, for a competition the activation-weighted mean of g and the largest r; for
    both p = max_i max(f(u_i), 1 - r_i) p_i."""
    n = u.shape[0]
    total = 0.0 * grp[0, 0]
    weight_sum = 0.0 * grp[0, 0]
    r = grp[0, 1]
    p = 0.0 * grp[0, 2]
    for i in range(n):
        o = sigmoid(u[i], beta)
        total = total + o * grp[i, 0]
        weight_sum = weight_sum + o
        if i > 0:
            r = km.minimum(r, grp[i, 1]) if aggregation == SEQUENCE else km.maximum(r, grp[i, 1])
        weight = km.maximum(o, 1.0 - grp[i, 1])
        p = km.maximum(p, weight * grp[i, 2]) if i > 0 else weight * grp[i, 2]
    if aggregation == SEQUENCE:
        out[0] = grp[n - 1, 0]
    else:
        out[0] = total / (weight_sum + 1e-12)
    out[1] = r
    out[2] = p


@kernel
def update(u, c, a, grp, C, W_i, W_g, inv_tau, k, dt, gate, o, du, dc, x_next, child):
    """One step of a discrete AD in one call: the next state [u; c] into ``x_next``
    (:func:`step`; with ``dt`` 0 the state as it is) and the children's activations at it
    (:func:`child_activations`, with this step's a) into ``child``. Returns whether the
    next state is finite."""
    n = u.shape[0]
    if dt > 0.0:
        finite = step(u, c, a, grp, C, W_i, W_g, inv_tau, k, dt, o, du, dc, x_next[:n],
                      x_next[n:])
    else:
        finite = True
        for i in range(n):
            x_next[i] = u[i]
            x_next[n + i] = c[i]
    child_activations(x_next[:n], k[1], gate, a, child)
    return finite


__all__ = [
    "COMPETITION",
    "SCALARS",
    "SEQUENCE",
    "child_activations",
    "outputs",
    "rates",
    "sigmoid",
    "signals",
    "step",
    "stimulus_terms",
    "update",
]
