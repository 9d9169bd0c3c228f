"""The task-space inverse dynamics' acceleration (paper Eq. 2) as one compiled kernel.

vdot_R = J# (a_y - Jdot v) - N xi for the controlled joints R, with the rows of tasks on one
coordinate merged (see :class:`~drake_hds.control.TaskSpaceInverseDynamics`). Float only.

With S = W^(1/2) J_R = U diag(s) V^T, J# t = V diag(s / (s^2 + lambda)) U^T W^(1/2) t is
(J_R^T W J_R + lambda I)^-1 J_R^T W t: a Cholesky solve of an n_R x n_R system whose condition
is at most |J_R^T W J_R| / lambda. The null-space projector N = I - V_N diag(s_N^2 /
(s_N^2 + lambda_N)) V_N^T needs the singular values themselves (lambda_N is tiny): the
eigenvalues s_N^2 and eigenvectors V_N of J_R^T W_N J_R, LAPACK's (numba's ``np.linalg.eigh``,
which reads SciPy's LAPACK bindings). Both equal the SVD forms; eigenvalue errors of about
1e-16 |J_R^T W_N J_R| are far below lambda_N.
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
def cholesky_solve(A, b):
    """x with A x = b for a symmetric positive definite A (overwritten by its factor)."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        d = np.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            e = A[i, j]
            for k in range(j):
                e -= A[i, k] * A[j, k]
            A[i, j] = e / d
    x = b.copy()
    for i in range(n):
        e = x[i]
        for k in range(i):
            e -= A[i, k] * x[k]
        x[i] = e / A[i, i]
    for i in range(n - 1, -1, -1):
        e = x[i]
        for k in range(i + 1, n):
            e -= A[k, i] * x[k]
        x[i] = e / A[i, i]
    return x


@compiled
def desired_acceleration(J, bias, G, v, merged, gains, commands, activations, regularization,
                         null_regularization, blending, damping, limit_gain, margin,
                         posture_gain, q_posture, q_R, v_R,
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
        posture_gain, q_posture: k_q and the controlled joints' posture (NaN: none); the pull
            is k_q (1 - a_arm), a_arm the largest activation of a row with an arm part.
    """
    M = J.shape[0]
    n_R = G.shape[1]
    J_R = J @ G
    Jv = J @ v
    W = np.zeros(M)
    W_N = np.zeros(M)
    weighted = np.zeros(M)
    arm_activation = 0.0
    for t in range(merged.shape[0]):
        m = merged[t]
        n2 = 0.0
        n2_arm = 0.0
        for j in range(n_R):
            n2 += J_R[m, j] * J_R[m, j]
            if j < n_arm:
                n2_arm += J_R[m, j] * J_R[m, j]
        a = activations[t]
        if n2_arm > 1e-12 and a > arm_activation:
            arm_activation = a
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
    # xi = d v_R + k_l grad H (the joint-limit barrier) + k_q (1 - a_arm) (q_R - q_posture),
    # a_arm the largest activation of a task row that moves the arm: the rest posture holds
    # only as far as no arm task is active.
    xi = damping * v_R
    rest = posture_gain * (1.0 - arm_activation)
    for j in range(n_R):
        if np.isfinite(q_posture[j]):
            xi[j] += rest * (q_R[j] - q_posture[j])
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
        A = J_R.T @ (J_R * W.reshape(-1, 1))
        for j in range(n_R):
            A[j, j] += regularization
        task = cholesky_solve(A, J_R.T @ (W * target))
        s2, V = np.linalg.eigh(J_R.T @ (J_R * W_N.reshape(-1, 1)))
        r = np.empty(n_R)
        for j in range(n_R):
            e = max(s2[j], 0.0)
            r[j] = e / (e + null_regularization)
        null = xi - V @ (r * (V.T @ xi))
    for j in range(n_R):
        vdot[j] = task[j] - null[j]
    if velocity_gain > 0.0:
        for j in range(n_arm):
            low = velocity_gain * (velocity_scale * v_lower[j] - v_R[j])
            high = velocity_gain * (velocity_scale * v_upper[j] - v_R[j])
            vdot[j] = min(max(vdot[j], low), high)


#: Results of :func:`controller_acceleration`.
DONE, NOT_FINITE, OUTSIDE_UNIT, FOLLOWED = 0, 1, 2, 3


@compiled
def followed_velocity(v, free_starts, followed_w2, followed_u2, v_out):
    """v with each free body's velocity [w; v] (at ``free_starts`` in v) scaled down to the
    followed speeds (|w|^2 <= followed_w2, |v|^2 <= followed_u2) into ``v_out``; returns
    whether any was scaled."""
    v_out[:] = v
    scaled = False
    for start in free_starts:
        w2 = v[start] ** 2 + v[start + 1] ** 2 + v[start + 2] ** 2
        u2 = v[start + 3] ** 2 + v[start + 4] ** 2 + v[start + 5] ** 2
        if w2 <= followed_w2 and u2 <= followed_u2:
            continue
        c = 1.0
        if w2 > followed_w2:
            c = min(c, np.sqrt(followed_w2 / w2))
        if u2 > followed_u2:
            c = min(c, np.sqrt(followed_u2 / u2))
        if c < 1.0:
            scaled = True
            for i in range(6):
                v_out[start + i] = c * v[start + i]
    return scaled


@compiled
def controller_acceleration(J, bias, G, v, follow, free_starts, followed_w2, followed_u2,
                            values, command_index, activation_index, merged, gains,
                            regularization, null_regularization, blending, damping,
                            limit_gain, margin, posture_gain, q_posture, q_R, v_R, q_lower,
                            q_upper, n_arm, velocity_gain, velocity_scale, v_lower, v_upper,
                            v_followed, vdot):
    """The controller's step in one call: checks the task inputs (``values``: every command
    and activation, read through ``command_index`` and ``activation_index``), bounds the
    free bodies' followed velocity and computes vdot_R (:func:`desired_acceleration`).

    Returns DONE; NOT_FINITE or OUTSIDE_UNIT (a command or activation that is not finite, an
    activation outside [0, 1]; nothing computed); or, with ``follow``, FOLLOWED where a free
    body's velocity was scaled: ``v_followed`` holds the followed velocities, and the caller
    calls again with the biases at them and ``follow`` false.
    """
    T = command_index.shape[0]
    commands = np.empty(T)
    activations = np.empty(T)
    for t in range(T):
        c = values[command_index[t]]
        a = values[activation_index[t]]
        if not (np.isfinite(c) and np.isfinite(a)):
            return NOT_FINITE
        if a < 0.0 or a > 1.0:
            return OUTSIDE_UNIT
        commands[t], activations[t] = c, a
    if follow and followed_velocity(v, free_starts, followed_w2, followed_u2, v_followed):
        return FOLLOWED
    desired_acceleration(J, bias, G, v, merged, gains, commands, activations, regularization,
                         null_regularization, blending, damping, limit_gain, margin,
                         posture_gain, q_posture, q_R, v_R,
                         q_lower, q_upper, n_arm, velocity_gain, velocity_scale, v_lower,
                         v_upper, vdot)
    return DONE
