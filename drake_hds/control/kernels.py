"""The task-space inverse dynamics' acceleration (paper Eq. 2) as one compiled kernel.

vdot_R = J# (a_y - Jdot v) - N xi for the controlled joints R, with the rows of tasks on one
coordinate merged (see :class:`~drake_hds.control.TaskSpaceInverseDynamics`). Float only; the
SVDs are LAPACK's, through numba's ``np.linalg`` (which reads SciPy's LAPACK bindings).
"""

from __future__ import annotations

import numpy as np

from drake_hds.kernel import compiled

#: Codes of the blending laws (TaskSpaceControllerConfig.blending).
RCS, PAPER = 0, 1
#: The joint-limit barrier's depth beyond which it continues linearly (fraction of the margin).
LIMIT_BARRIER_CAP = 0.95


@compiled
def blending_weight(a, row_norm_sq, lambda0, blending):
    """The row weight w(a) of W_y (see :func:`~drake_hds.control.blending_weights`)."""
    if blending == PAPER:
        return a
    n2 = max(row_norm_sq, 1e-12)
    return a * (0.01 * lambda0) ** (1.0 - a) + lambda0 * a / n2


@compiled
def limit_barrier_gradient(s):
    """Gradient (per unit margin) of the joint-limit potential at depth s into the zone: 0 for
    s <= 0, s / (1 - s) up to the cap, then linear with the slope there."""
    c = LIMIT_BARRIER_CAP
    inside = min(max(s, 0.0), c)
    return inside / (1.0 - inside) + max(s - c, 0.0) / ((1.0 - c) * (1.0 - c))


@compiled
def desired_acceleration(J, bias, G, v, merged, gains, commands, activations, regularization,
                         null_regularization, blending, damping, limit_gain, margin, q_R, v_R,
                         q_lower, q_upper, n_arm, velocity_gain, velocity_scale, v_lower,
                         v_upper, vdot):
    """vdot_R (n_R) into ``vdot``.

    Args:
        J, bias: the used coordinates' rows (M x nv, M) of J and Jdot v.
        G: (nv x n_R) v = G v_R.
        v: the plant velocities (the followed ones).
        merged: (T,) for each task row, its row among the M.
        gains, commands, activations: (T,) each task row's k, ydot_des and a.
        q_lower, q_upper: the controlled joints' limits (inf: none); v_lower, v_upper the arm
            joints' velocity limits.
    """
    M = J.shape[0]
    n_R = G.shape[1]
    J_R = J @ G
    Jv = J @ v
    W = np.zeros(M)
    W_N = np.zeros(M)
    weighted = np.zeros(M)
    for t in range(merged.shape[0]):
        m = merged[t]
        n2 = 0.0
        for j in range(n_R):
            n2 += J_R[m, j] * J_R[m, j]
        a = activations[t]
        w = blending_weight(a, n2, regularization, blending)
        W[m] += w
        W_N[m] += blending_weight(a, n2, null_regularization, blending)
        weighted[m] += w * (-gains[t] * (Jv[m] - commands[t]))
    target = np.zeros(M)
    for m in range(M):
        if W[m] > 0.0:
            target[m] = weighted[m] / W[m] - bias[m]
        else:
            target[m] = -bias[m]
    # xi = d v_R + k_l grad H (the joint-limit barrier).
    xi = damping * v_R
    for j in range(n_R):
        if np.isfinite(q_upper[j]):
            xi[j] += limit_gain * margin * limit_barrier_gradient(
                (q_R[j] - (q_upper[j] - margin)) / margin)
        if np.isfinite(q_lower[j]):
            xi[j] -= limit_gain * margin * limit_barrier_gradient(
                ((q_lower[j] + margin) - q_R[j]) / margin)
    if M == 0:
        task = np.zeros(n_R)
        null = xi
    else:
        # J# = V diag(s / (s^2 + lambda)) U^T W^(1/2), N = I - V_N diag(s_N^2 / (s_N^2 +
        # lambda_N)) V_N^T, from the SVDs of W^(1/2) J_R and W_N^(1/2) J_R.
        sw = np.sqrt(W)
        U, s, Vt = np.linalg.svd(J_R * sw.reshape(-1, 1), full_matrices=False)
        task = Vt.T @ ((U.T @ (sw * target)) * (s / (s * s + regularization)))
        _, s_N, Vt_N = np.linalg.svd(J_R * np.sqrt(W_N).reshape(-1, 1), full_matrices=False)
        r = s_N * s_N / (s_N * s_N + null_regularization)
        null = xi - Vt_N.T @ (r * (Vt_N @ xi))
    for j in range(n_R):
        vdot[j] = task[j] - null[j]
    if velocity_gain > 0.0:
        for j in range(n_arm):
            low = velocity_gain * (velocity_scale * v_lower[j] - v_R[j])
            high = velocity_gain * (velocity_scale * v_upper[j] - v_R[j])
            vdot[j] = min(max(vdot[j], low), high)
