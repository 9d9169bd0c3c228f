"""One neuron of the activation dynamics (paper Eq. 3-4), elementwise on numpy arrays, for the
analysis of its fixed points and bifurcations (:mod:`drake_hds.neural.analysis`) and figures.

Every function here takes numpy arrays (or scalars) whose elements are ``float``,
``AutoDiffXd`` or ``symbolic.Expression``, and returns values of the same type. The network
the simulation runs is :mod:`drake_hds.neural.kernels`, with the same equations.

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

import numpy as np
from pydrake.symbolic import Expression, Variable
from pydrake.symbolic import tanh as _symbolic_tanh

#: Order of the stimulus terms on an ActivationDynamics' ``stimulus_terms`` port.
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


def _is_symbolic(values) -> bool:
    if isinstance(values, (Expression, Variable)):
        return True
    if not isinstance(values, np.ndarray) or values.dtype != object:
        return False
    return any(isinstance(v, (Expression, Variable)) for v in values.ravel())
