"""Neuron math of the activation dynamics (paper Eq. 3-10), written once for every scalar type.

Every function here takes numpy arrays (or scalars) whose elements are ``float``,
``AutoDiffXd`` or ``symbolic.Expression``, and returns values of the same type, so the same
code serves simulation, linearisation (autodiff) and symbolic analysis.

The neuron potential ``u`` follows (Eq. 3)::

    tau du/dt = -u - kappa u^3 + h + w0 f(u) + s

with the logistic output (Eq. 4) ``f(u) = 1 / (1 + exp(-beta u))`` and the stimulus ``s``
(Eq. 5-10). Signs follow the reading notes of the project: the weight matrices carry their own
sign and enter with a plus, while the responsibility, prediction-error and predicted-cost terms
inhibit with positive weights::

    s_i = w_e a_AD                                  (base excitation, Eq. 5)
        + sum_{k != i} W_i[i, k] f(u_k)             (recurrent, Eq. 6)
        + sum_j W_g[i, j] g_j                       (goal distance, Eq. 7)
        - w_r (1 - r_i)                             (responsibility, Eq. 8)
        - w_p p_i                                   (prediction error, Eq. 9)
        - w_c c_i                                   (predicted cost, Eq. 10)

The diagonal of ``W_i`` is the self-excitation ``w0`` (Eq. 12); it is counted once, in the
neuron term ``w0 f(u_i)``, and never in the recurrent stimulus.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.symbolic import Expression, Variable
from pydrake.symbolic import max as _symbolic_max
from pydrake.symbolic import min as _symbolic_min
from pydrake.symbolic import tanh as _symbolic_tanh

#: Order of the stimulus terms in :class:`StimulusTerms` and on the ``stimulus_terms`` port.
STIMULUS_TERM_NAMES = (
    "base_excitation",
    "recurrent",
    "goal_distance",
    "responsibility",
    "prediction_error",
    "predicted_cost",
)


def _as_array(x):
    # Scalars (float, AutoDiffXd, Expression, Variable) pass through unchanged: wrapping a
    # symbolic scalar in a 0-d object array makes numpy report spurious floating-point errors.
    return np.asarray(x) if isinstance(x, (list, tuple)) else x


def sigmoid(u, beta):
    """The neuron output f(u) = 1 / (1 + exp(-beta u)) (paper Eq. 4), elementwise.

    Evaluated as the identical ``(1 + tanh(beta u / 2)) / 2``, which cannot overflow.
    """
    x = 0.5 * beta * _as_array(u)
    if _is_symbolic(x):
        # numpy's tanh on Expressions works but reports spurious floating-point errors.
        if isinstance(x, np.ndarray):
            tanh = np.array([_symbolic_tanh(v) for v in x.ravel()]).reshape(x.shape)
        else:
            tanh = _symbolic_tanh(x)
    else:
        tanh = np.tanh(x)
    return 0.5 + 0.5 * tanh


def sigmoid_derivative(u, beta):
    """df/du = beta f (1 - f), elementwise."""
    f = sigmoid(u, beta)
    return beta * f * (1.0 - f)


def neuron_rate(u, s, *, h, w0, beta, kappa):
    """The right-hand side ``tau du/dt = -u - kappa u^3 + h + w0 f(u) + s`` (paper Eq. 3).

    Returns ``tau du/dt`` (divide by tau for du/dt). ``s`` is the stimulus without the
    self-excitation.
    """
    u = _as_array(u)
    return -u - kappa * u**3 + h + w0 * sigmoid(u, beta) + s


def neuron_rate_derivative(u, *, w0, beta, kappa):
    """d(tau du/dt)/du = -1 - 3 kappa u^2 + w0 beta f (1 - f): the eigenvalue times tau."""
    u = _as_array(u)
    return -1.0 - 3.0 * kappa * u**2 + w0 * sigmoid_derivative(u, beta)


class StimulusTerms(NamedTuple):
    """The stimulus of Eq. 5-10, one array of length N per term (signed as they enter s)."""

    base_excitation: np.ndarray
    recurrent: np.ndarray
    goal_distance: np.ndarray
    responsibility: np.ndarray
    prediction_error: np.ndarray
    predicted_cost: np.ndarray

    def total(self):
        """s = the sum of all terms."""
        return (
            self.base_excitation
            + self.recurrent
            + self.goal_distance
            + self.responsibility
            + self.prediction_error
            + self.predicted_cost
        )


def stimulus_terms(
    *,
    o,
    a_AD,
    g,
    r,
    p,
    c,
    W_i_offdiag: np.ndarray,
    W_g: np.ndarray,
    w_e: float,
    w_r: float,
    w_p: float,
    w_c: float,
) -> StimulusTerms:
    """The stimulus terms of Eq. 5-10 for N neurons.

    Args:
        o: (N,) neuron outputs f(u).
        a_AD: scalar activation of the controlling (parent) activation dynamics.
        g, r, p: (N,) goal distances, responsibilities and prediction errors of the children.
        c: (N,) decaying predicted-cost inhibitions (Eq. 11).
        W_i_offdiag: (N, N) recurrent weights with a zero diagonal (self-excitation is separate).
        W_g: (N, N) goal-distance weights; row i is the neuron that receives.
        w_e, w_r, w_p, w_c: the scalar weights of Eq. 5, 8, 9, 10.
    """
    n = len(o)
    return StimulusTerms(
        base_excitation=np.full(n, w_e) * a_AD,
        recurrent=W_i_offdiag @ o,
        goal_distance=W_g @ g,
        responsibility=-w_r * (1.0 - np.asarray(r)),
        prediction_error=-w_p * np.asarray(p),
        predicted_cost=-w_c * np.asarray(c),
    )


def _is_symbolic(values) -> bool:
    if isinstance(values, (Expression, Variable)):
        return True
    if not isinstance(values, np.ndarray) or values.dtype != object:
        return False
    flat = values.ravel()
    return any(isinstance(v, (Expression, Variable)) for v in flat)


def elementwise_max(a, b):
    """max(a, b) elementwise for float, AutoDiffXd and Expression elements."""
    a, b = np.broadcast_arrays(np.asarray(a), np.asarray(b))
    if a.dtype != object and b.dtype != object:
        return np.maximum(a, b)
    pairs = zip(a.ravel(), b.ravel(), strict=True)
    if _is_symbolic(a) or _is_symbolic(b):
        values = [_symbolic_max(x, y) for x, y in pairs]
    else:
        values = [x if x >= y else y for x, y in pairs]
    return np.array(values).reshape(a.shape)


def _reduce(values, symbolic_op, keep_first):
    values = np.asarray(values)
    symbolic = _is_symbolic(values)
    result = values[0]
    for v in values[1:]:
        result = symbolic_op(result, v) if symbolic else (result if keep_first(result, v) else v)
    return result


def reduce_max(values):
    """The largest element of a 1-D array, for every scalar type."""
    values = np.asarray(values)
    if values.dtype != object:
        return values.max()
    return _reduce(values, _symbolic_max, lambda a, b: a >= b)


def reduce_min(values):
    """The smallest element of a 1-D array, for every scalar type."""
    values = np.asarray(values)
    if values.dtype != object:
        return values.min()
    return _reduce(values, _symbolic_min, lambda a, b: a <= b)
