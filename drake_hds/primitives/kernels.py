"""The equations of the movement primitives as kernels (paper Section II, Eq. 1).

Compiled for float and run as written for AutoDiffXd and Expression (:mod:`drake_hds.kernel`).
Each kind of primitive part has three kernels, called by
:class:`~drake_hds.primitives.MovementPrimitive` with the part's slices of its inputs and state:

- ``*_command``: ydot_des = f(y, DS state), the desired task velocity (Eq. 1);
- ``*_signals``: (g, r, p) of the part: goal distance, responsibility, prediction error;
- ``*_advance``: with ``dt`` 0 the time derivatives of the part's state [y_hat; DS state],
  with ``dt`` > 0 the state after one exponential-Euler step of ``dt``.

The prediction y_hat (every part) is the continuous-time form of the paper's
y_hat = y + dt ydot::

    d(y_hat)/dt = a ydot_des + (1 - a) ydot + (y - y_hat) / T_p

Its step takes the linear decay 1/T_p of the error e = y - y_hat exactly, with y moving at its
measured rate ydot over the step: y_hat + phi f + (h - phi) ydot, phi =
:func:`~drake_hds.interface.exponential_step_factor` (1/T_p, h), f the rate above. Every DS
state that follows a signal with a known decay (a latched goal following y, the expected force
following the measured one, a DMP's phase and velocity) is stepped the same way.

Arguments common to the kernels: ``goal`` (n), ``y`` (n) and ``ydot`` (m) from the task
state, ``x`` the part's state, ``a`` the activation in [0, 1], ``cmd`` (m) the part's command,
``k`` the part's constants (a float array; its layout is given per kind below), and ``out``
the array written.
"""

from __future__ import annotations

from drake_hds import kernel as km
from drake_hds.interface import exponential_step_factor
from drake_hds.kernel import kernel

# ------------------------------------------------------------------------------ responsibility

#: Codes of the responsibility models in :func:`responsibility`.
CONSTANT, GAUSSIAN_MIXTURE, SIGMOID, REACH = 0, 1, 2, 3


@kernel
def responsibility(kind, s, model, K, d):
    """r in [0, 1] for the situation s (d) and the model's constants ``model``: [value]
    (CONSTANT); [centers (K d); 1/widths (K d); weights (K)] for the unnormalised Gaussian
    mixture min(1, sum_k w_k exp(-1/2 |(s - c_k) / sigma_k|^2)) (GAUSSIAN_MIXTURE); or
    [direction (d); threshold; steepness] for the logistic function of steepness
    (direction . s - threshold), written so that exp never overflows (SIGMOID); or
    [center (d); reach; 1/softness] for the same function of (reach - |s - center|)
    (REACH)."""
    if kind == CONSTANT:
        return model[0]
    if kind == GAUSSIAN_MIXTURE:
        r = 0.0
        for j in range(K):
            q = 0.0
            for i in range(d):
                e = (s[i] - model[j * d + i]) * model[K * d + j * d + i]
                q = q + e * e
            r = r + model[2 * K * d + j] * km.exp(-0.5 * q)
        return km.minimum(1.0, r)
    z = 0.0
    if kind == REACH:
        for i in range(d):
            z = z + (s[i] - model[i]) * (s[i] - model[i])
        z = model[d + 1] * (model[d] - km.sqrt(z))
    else:
        for i in range(d):
            z = z + model[i] * s[i]
        z = model[d + 1] * (z - model[d])
    e = km.exp(-km.fabs(z))
    return km.where(z >= 0.0, 1.0 / (1.0 + e), e / (1.0 + e))


# ------------------------------------------------------------------------------ vector helpers


@kernel
def distance(a, b, n):
    """|a - b| over the first n elements."""
    total = 0.0
    for i in range(n):
        d = a[i] - b[i]
        total = total + d * d
    return km.sqrt(total)


@kernel
def follow(z, f, rate, zdot, h):
    """z after one exponential-Euler step of h: z follows a signal that moves at zdot with
    the linear gain ``rate``, at the rate f (see the module docstring)."""
    phi = exponential_step_factor(rate, h)
    return z + phi * f + (h - phi) * zdot


# ------------------------------------------------------------------------------ linear attractor
# k = [K, v_max, 1/goal_range, T_p, 1/error_scale, latched, 1/T_L, avoid, 1/influence^2];
# box = [center (n), half extents (n)] (avoid only). State [y_hat (n); y_L (n, latched)].

ATTRACTOR_CONSTANTS = ("gain", "max_speed", "inv_goal_range", "T_p", "inv_error_scale",
                       "latched", "inv_latch_time", "avoid", "inv_influence2")


@kernel
def attractor_target(goal, x, i, n, latched):
    """y*_i: the goal, plus y_L for a latched goal."""
    return goal[i] + x[n + i] if latched else goal[i]


@kernel
def attractor_command(goal, y, x, k, box, out):
    """ydot_des = sat(K (y* - y)) (m = n), around the avoided box if any."""
    n = y.shape[0]
    K, v_max, latched, avoid = k[0], k[1], k[5], k[7]
    norm2 = 0.0
    for i in range(n):
        v = K * (attractor_target(goal, x, i, n, latched) - y[i])
        out[i] = v
        norm2 = norm2 + v * v
    # sat(v) = v min(1, v_max / |v|), written without a branch or a division by zero.
    scale = v_max / km.maximum(km.sqrt(norm2), v_max)
    for i in range(n):
        out[i] = out[i] * scale
    if avoid:
        # f less its part towards the box within its influence (AvoidBox): o = y - (the
        # box's point nearest to y), 0 inside the box.
        o2 = 0.0
        fo = 0.0
        for i in range(n):
            d = y[i] - box[i]
            o = d - km.clip(d, -box[n + i], box[n + i])
            o2 = o2 + o * o
            fo = fo + out[i] * o
        w = km.maximum(0.0, 1.0 - o2 * k[8])
        c = w * km.minimum(0.0, fo) / km.maximum(o2, 1e-12)
        for i in range(n):
            d = y[i] - box[i]
            out[i] = out[i] - c * (d - km.clip(d, -box[n + i], box[n + i]))


@kernel
def attractor_goal_distance(goal, y, x, k):
    """|y* - y| / goal_range, before clipping."""
    n = y.shape[0]
    total = 0.0
    for i in range(n):
        d = attractor_target(goal, x, i, n, k[5]) - y[i]
        total = total + d * d
    return km.sqrt(total) * k[2]


@kernel
def attractor_signals(goal, y, x, k, r, out):
    """(g, r, p): g = clip(|y* - y| / goal_range, 0, 1), p = min(1, |y - y_hat| /
    error_scale)."""
    out[0] = km.clip(attractor_goal_distance(goal, y, x, k), 0.0, 1.0)
    out[1] = r
    out[2] = km.minimum(1.0, distance(y, x, y.shape[0]) * k[4])


@kernel
def prediction_advance(y, ydot, x, a, cmd, T_p, dt, out):
    """The vector y_hat's rate (dt 0) or step (dt > 0) into out[:n] (m = n)."""
    b = 1.0 - a
    inv_T_p = 1.0 / T_p
    for i in range(y.shape[0]):
        f = a * cmd[i] + b * ydot[i] + (y[i] - x[i]) * inv_T_p
        out[i] = follow(x[i], f, inv_T_p, ydot[i], dt) if dt > 0.0 else f


@kernel
def attractor_advance(y, ydot, x, a, cmd, k, dt, out):
    """[y_hat; y_L] rates or step: y_L follows y with the gain (1 - a) / T_L."""
    prediction_advance(y, ydot, x, a, cmd, k[3], dt, out)
    if k[5]:
        n = y.shape[0]
        rate = (1.0 - a) * k[6]
        for i in range(n):
            f = rate * (y[i] - x[n + i])
            out[n + i] = follow(x[n + i], f, rate, ydot[i], dt) if dt > 0.0 else f


# ------------------------------------------------------------------------------ fingers close
# The linear attractor's k, then [1/grasp_force, position_weight, 1/T_F, 1/force_error,
# reads_load, 1/load_error, 1/T_rise, 1/T_release] (FINGERS_CONSTANTS). grasp = [F, L].
# State [y_hat (n); F_hat; L_hat (reads_load)].

FINGERS_CONSTANTS = ("inv_grasp_force", "position_weight", "inv_force_time",
                     "inv_force_error", "reads_load", "inv_load_error", "inv_load_rise",
                     "inv_load_release")
_F = len(ATTRACTOR_CONSTANTS)


@kernel
def fingers_signals(goal, y, x, k, r, grasp, out):
    """g = g_F (1 - w (1 - g_q)), g_F = max(0, 1 - F / grasp_force), g_q the attractor's;
    p = min(1, max(p_y, (F_hat - F) / force_error, (L_hat - L) / load_error))."""
    n = y.shape[0]
    g_q = km.minimum(1.0, attractor_goal_distance(goal, y, x, k))
    g_F = km.maximum(0.0, 1.0 - grasp[0] * k[_F])
    out[0] = km.clip(g_F * (1.0 - k[_F + 1] * (1.0 - g_q)), 0.0, 1.0)
    out[1] = r
    p = km.maximum(distance(y, x, n) * k[4], (x[n] - grasp[0]) * k[_F + 3])
    if k[_F + 4]:
        p = km.maximum(p, (x[n + 1] - grasp[1]) * k[_F + 5])
    out[2] = km.minimum(1.0, p)


@kernel
def fingers_advance(y, ydot, x, a, cmd, k, grasp, dt, out):
    """[y_hat; F_hat; L_hat] rates or step: F_hat follows F with 1/T_F; L_hat follows a
    rising L with 1/T_rise and a falling one with 1/T_release."""
    prediction_advance(y, ydot, x, a, cmd, k[3], dt, out)
    n = y.shape[0]
    f = (grasp[0] - x[n]) * k[_F + 2]
    out[n] = follow(x[n], f, k[_F + 2], 0.0, dt) if dt > 0.0 else f
    if k[_F + 4]:
        d = grasp[1] - x[n + 1]
        rate = km.where(d > 0.0, k[_F + 6], k[_F + 7])
        f = d * rate
        out[n + 1] = follow(x[n + 1], f, rate, 0.0, dt) if dt > 0.0 else f


# ------------------------------------------------------------------------------ orientation
# y = quaternion (w, x, y, z) of R_AB, ydot = w_AB_A (3). k = [K, w_max, 1/goal_range, T_p,
# 1/error_scale, latched, 1/T_L]. State [y_hat (4); q_L (4, latched)].

ORIENTATION_CONSTANTS = ("gain", "max_speed", "inv_goal_range", "T_p", "inv_error_scale",
                         "latched", "inv_latch_time")


@kernel
def relative_quaternion(q_from, q_to, d):
    """d = q_to conj(q_from), the rotation from q_from to q_to (in the common frame)."""
    w1, x1, y1, z1 = q_to[0], q_to[1], q_to[2], q_to[3]
    w2, x2, y2, z2 = q_from[0], q_from[1], q_from[2], q_from[3]
    d[0] = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    d[1] = -w1 * x2 + w2 * x1 - y1 * z2 + z1 * y2
    d[2] = -w1 * y2 + w2 * y1 - z1 * x2 + x1 * z2
    d[3] = -w1 * z2 + w2 * z1 - x1 * y2 + y1 * x2


@kernel
def orientation_target(goal, x, latched, q):
    """The goal quaternion into q: the goal, or the goal times q_L (latched; q_L is not
    normalised: the rotation vector and the angle do not depend on the norms)."""
    if latched:
        w1, x1, y1, z1 = goal[0], goal[1], goal[2], goal[3]
        w2, x2, y2, z2 = x[4], x[5], x[6], x[7]
        q[0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
        q[1] = w1 * x2 + w2 * x1 + y1 * z2 - z1 * y2
        q[2] = w1 * y2 + w2 * y1 + z1 * x2 - x1 * z2
        q[3] = w1 * z2 + w2 * z1 + x1 * y2 - y1 * x2
    else:
        for i in range(4):
            q[i] = goal[i]


@kernel
def rotation_angle(q_from, q_to, d):
    """The angle in [0, pi] between two orientations (quaternions of any norm):
    2 atan2(|d_xyz|, |d_w|) of d = q_to conj(q_from) (``d`` scratch, 4)."""
    relative_quaternion(q_from, q_to, d)
    return 2.0 * km.atan2(km.sqrt(d[1] * d[1] + d[2] * d[2] + d[3] * d[3]), km.fabs(d[0]))


@kernel
def orientation_command(goal, y, x, k, scratch, out):
    """ydot_des = K e min(1, w_max / (K |e|)) for e the rotation vector of R_AG R_AB^T
    (``scratch``: 8). With d = q_G conj(y) taken with d_w >= 0, e = k d_xyz with
    k = 2 atan2(s, d_w) / s, s = |d_xyz|; s' = max(s, 1e-300) replaces the small-angle
    branch k = 2 / d_w (atan2(s', w) / s' is 1 / w to rounding for s' << w)."""
    q = scratch[:4]
    d = scratch[4:]
    orientation_target(goal, x, k[5], q)
    relative_quaternion(y, q, d)
    s = km.maximum(km.sqrt(d[1] * d[1] + d[2] * d[2] + d[3] * d[3]), 1e-300)
    sign = km.where(d[0] < 0.0, -1.0, 1.0)
    c = km.minimum((2.0 * k[0]) * km.atan2(s, km.fabs(d[0])), k[1]) / sign / s
    for i in range(3):
        out[i] = c * d[i + 1]


@kernel
def orientation_signals(goal, y, x, k, r, scratch, out):
    """g = clip(angle(y, y*) / goal_range, 0, 1), p = min(1, angle(y_hat, y) /
    error_scale) (``scratch``: 8)."""
    q = scratch[:4]
    d = scratch[4:]
    orientation_target(goal, x, k[5], q)
    out[0] = km.clip(rotation_angle(y, q, d) * k[2], 0.0, 1.0)
    out[1] = r
    out[2] = km.minimum(1.0, rotation_angle(x, y, d) * k[4])


@kernel
def quaternion_rate(q, v, i):
    """Element i of 1/2 (0, v) q: the rate of the quaternion q (w, x, y, z) turning at the
    angular velocity v, expressed in the frame it is measured in."""
    w, qx, qy, qz = q[0], q[1], q[2], q[3]
    vx, vy, vz = v[0], v[1], v[2]
    if i == 0:
        return -0.5 * (vx * qx + vy * qy + vz * qz)
    if i == 1:
        return 0.5 * (vx * w + vy * qz - vz * qy)
    if i == 2:
        return 0.5 * (vy * w + vz * qx - vx * qz)
    return 0.5 * (vz * w + vx * qy - vy * qx)


@kernel
def orientation_advance(y, ydot, x, a, cmd, k, scratch, dt, out):
    """[y_hat; q_L] rates or step: y_hat turns at v_exp = a ydot_des + (1 - a) w and is
    corrected towards y with 1/T_p; q_L follows y (with y's sign nearest to q_L) with the gain
    (1 - a) / T_L. ``scratch``: 3."""
    v = scratch[:3]
    b = 1.0 - a
    for j in range(3):
        v[j] = a * cmd[j] + b * ydot[j]
    inv_T_p = 1.0 / k[3]
    for i in range(4):
        f = quaternion_rate(x, v, i) + (y[i] - x[i]) * inv_T_p
        out[i] = follow(x[i], f, inv_T_p, quaternion_rate(y, ydot, i), dt) if dt > 0.0 else f
    if k[5]:
        dot = y[0] * x[4] + y[1] * x[5] + y[2] * x[6] + y[3] * x[7]
        sign = km.where(dot >= 0.0, 1.0, -1.0)
        rate = (1.0 - a) * k[6]
        for i in range(4):
            f = rate * (y[i] / sign - x[4 + i])
            out[4 + i] = (follow(x[4 + i], f, rate, quaternion_rate(y, ydot, i) / sign, dt)
                          if dt > 0.0 else f)


# ------------------------------------------------------------------------------ DMP
# k = [tau, alpha_z, beta_z, alpha_x, 1/goal_range, T_p, 1/error_scale]; basis = [c (N); h (N)];
# W (n, N); scaling = [scaled (n); 1/amplitude (n)]. State [y_hat (n); x (1); z (n); y0 (n)].

DMP_CONSTANTS = ("tau", "alpha_z", "beta_z", "alpha_x", "inv_goal_range", "T_p",
                 "inv_error_scale")


@kernel
def dmp_command(x, k, out):
    """ydot_des = z / tau (the state only)."""
    n = out.shape[0]
    for i in range(n):
        out[i] = x[n + 1 + i] / k[0]


@kernel
def dmp_signals(goal, y, x, k, r, out):
    """g = max(clip(|y* - y| / goal_range, 0, 1), phase), p = min(1, |y - y_hat| /
    error_scale)."""
    n = y.shape[0]
    out[0] = km.clip(km.maximum(distance(goal, y, n) * k[4], x[n]), 0.0, 1.0)
    out[1] = r
    out[2] = km.minimum(1.0, distance(y, x, n) * k[6])


@kernel
def dmp_forcing(phase, goal, y0, W, basis, scaling, j):
    """f_j(x) = sum_i psi_i w_ji / sum_i psi_i x (y*_j - y0_j) / (demo amplitude), with
    psi_i = exp(-h_i (x - c_i)^2); a dimension whose demonstration did not move is not
    scaled."""
    N = W.shape[1]
    weighted = 0.0
    total = 0.0
    for i in range(N):
        e = phase - basis[i]
        psi = km.exp(-basis[N + i] * e * e)
        weighted = weighted + W[j, i] * psi
        total = total + psi
    n = W.shape[0]
    scale = (goal[j] - y0[j]) * scaling[n + j] if scaling[j] else 1.0
    return weighted / total * phase * scale


@kernel
def dmp_advance(goal, y, ydot, x, a, cmd, k, W, basis, scaling, dt, out):
    """[y_hat; x; z; y0] rates or step: tau dz/dt = a [alpha_z (beta_z (y* - y) - z) + f(x)],
    tau dx/dt = -a alpha_x x, y0 constant; x and z with their decays a alpha / tau exact."""
    n = y.shape[0]
    tau, alpha_z, beta_z, alpha_x = k[0], k[1], k[2], k[3]
    prediction_advance(y, ydot, x, a, cmd, k[5], dt, out)
    phase = x[n]
    f_x = -a * alpha_x * phase / tau
    out[n] = follow(phase, f_x, a * alpha_x / tau, 0.0, dt) if dt > 0.0 else f_x
    y0 = x[2 * n + 1 :]
    for j in range(n):
        z = x[n + 1 + j]
        f_z = a * (alpha_z * (beta_z * (goal[j] - y[j]) - z)
                   + dmp_forcing(phase, goal, y0, W, basis, scaling, j)) / tau
        out[n + 1 + j] = follow(z, f_z, a * alpha_z / tau, 0.0, dt) if dt > 0.0 else f_z
        out[2 * n + 1 + j] = x[2 * n + 1 + j] if dt > 0.0 else 0.0 * z


# ------------------------------------------------------------------------------ a whole primitive
# A primitive of P parts is a table ``ints`` (P x NUM_INTS, the columns below) and one flat
# array ``data`` of every part's constants; the drivers run each part's kernels on its slices
# of the inputs and the state and combine the parts, in one call per output or update.

LINEAR, FINGERS, ORIENTATION, DMP = 0, 1, 2, 3
(KIND, N, M, NUM_DS, Y0, S0, X0, C0, G0, K0, K_LEN, BOX0, R_KIND, R0, R_LEN, R_K, R_D, R_SRC,
 DMP_N, DMP_W0, DMP_BASIS0, DMP_SCALING0) = range(22)
NUM_INTS = 22
#: Sources of a part's situation (R_SRC).
FROM_SITUATION, FROM_TASK_STATE, FROM_NOTHING = 0, 1, 2
#: The scratch a driver needs, per call.
SCRATCH = 16


@kernel
def primitive_command(ints, data, goals, task, x, scratch, out):
    """ydot_des of every part into ``out`` (sum_k m_k)."""
    for p in range(ints.shape[0]):
        kind, n = ints[p, KIND], ints[p, N]
        y0, x0, c0, g0 = ints[p, Y0], ints[p, X0], ints[p, C0], ints[p, G0]
        k = data[ints[p, K0] : ints[p, K0] + ints[p, K_LEN]]
        y = task[y0 : y0 + n]
        xs = x[x0 : x0 + n + ints[p, NUM_DS]]
        goal = goals[g0 : g0 + n]
        o = out[c0 : c0 + ints[p, M]]
        if kind == LINEAR or kind == FINGERS:
            box0 = ints[p, BOX0]
            box = data[box0 : box0 + 2 * n] if box0 >= 0 else data[0:0]
            attractor_command(goal, y, xs, k, box, o)
        elif kind == ORIENTATION:
            orientation_command(goal, y, xs, k, scratch[:8], o)
        else:
            dmp_command(xs, k, o)


@kernel
def primitive_signals(ints, data, goals, task, situation, grasp, x, scratch, out):
    """(g, r, p) into ``out``: g = max, r = min and p = max over the parts."""
    for p in range(ints.shape[0]):
        kind, n = ints[p, KIND], ints[p, N]
        y0, x0, g0 = ints[p, Y0], ints[p, X0], ints[p, G0]
        k = data[ints[p, K0] : ints[p, K0] + ints[p, K_LEN]]
        y = task[y0 : y0 + n]
        xs = x[x0 : x0 + n + ints[p, NUM_DS]]
        goal = goals[g0 : g0 + n]
        source, d = ints[p, R_SRC], ints[p, R_D]
        if source == FROM_SITUATION:
            s = situation[ints[p, S0] : ints[p, S0] + d]
        elif source == FROM_TASK_STATE:
            s = y
        else:
            s = y[0:0]
        r = responsibility(ints[p, R_KIND], s, data[ints[p, R0] : ints[p, R0] + ints[p, R_LEN]],
                           ints[p, R_K], d)
        grp = scratch[:3]
        if kind == LINEAR:
            attractor_signals(goal, y, xs, k, r, grp)
        elif kind == FINGERS:
            fingers_signals(goal, y, xs, k, r, grasp, grp)
        elif kind == ORIENTATION:
            orientation_signals(goal, y, xs, k, r, scratch[3:11], grp)
        else:
            dmp_signals(goal, y, xs, k, r, grp)
        if p == 0:
            out[0], out[1], out[2] = grp[0], grp[1], grp[2]
        else:
            out[0] = km.maximum(out[0], grp[0])
            out[1] = km.minimum(out[1], grp[1])
            out[2] = km.maximum(out[2], grp[2])


@kernel
def primitive_advance(ints, data, goals, task, x, a, cmd, grasp, dt, scratch, out):
    """Every part's state rates (dt 0) or next state (dt > 0) into ``out``; returns whether
    every value is finite (always True for a symbolic scalar type)."""
    for p in range(ints.shape[0]):
        kind, n, m = ints[p, KIND], ints[p, N], ints[p, M]
        y0, x0, c0 = ints[p, Y0], ints[p, X0], ints[p, C0]
        size = n + ints[p, NUM_DS]
        k = data[ints[p, K0] : ints[p, K0] + ints[p, K_LEN]]
        y = task[y0 : y0 + n]
        ydot = task[y0 + n : y0 + n + m]
        xs = x[x0 : x0 + size]
        c = cmd[c0 : c0 + m]
        o = out[x0 : x0 + size]
        if kind == LINEAR:
            attractor_advance(y, ydot, xs, a, c, k, dt, o)
        elif kind == FINGERS:
            fingers_advance(y, ydot, xs, a, c, k, grasp, dt, o)
        elif kind == ORIENTATION:
            orientation_advance(y, ydot, xs, a, c, k, scratch[:3], dt, o)
        else:
            num_basis = ints[p, DMP_N]
            W = data[ints[p, DMP_W0] : ints[p, DMP_W0] + n * num_basis].reshape((n, num_basis))
            basis = data[ints[p, DMP_BASIS0] : ints[p, DMP_BASIS0] + 2 * num_basis]
            scaling = data[ints[p, DMP_SCALING0] : ints[p, DMP_SCALING0] + 2 * n]
            goal = goals[ints[p, G0] : ints[p, G0] + n]
            dmp_advance(goal, y, ydot, xs, a, c, k, W, basis, scaling, dt, o)
    finite = True
    for i in range(out.shape[0]):
        if not km.isfinite(out[i]):
            finite = False
    return finite


@kernel
def primitive_update(ints, data, goals, task, next_task, situation, grasp, x, a, dt, scratch,
                     command, signals, x_next):
    """One step of a discrete primitive in one call: its outputs for the step that follows
    (``command`` = [ydot_des; a] and ``signals`` = (g, r, p), from the state x and the inputs
    of this step) and its next state (from ``next_task``, the task state with the rate of y
    over the step); returns whether the next state is finite."""
    m = command.shape[0] - 1
    primitive_command(ints, data, goals, task, x, scratch, command[:m])
    command[m] = a
    primitive_signals(ints, data, goals, task, situation, grasp, x, scratch, signals)
    return primitive_advance(ints, data, goals, next_task, x, a, command, grasp, dt, scratch,
                             x_next)
