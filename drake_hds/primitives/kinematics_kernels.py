"""Every task coordinate's y, ydot, J and Jdot v from the kinematics of a few frames, compiled.

The plant gives, once per plant state and per moving frame F (:mod:`drake_hds.primitives.
task_coordinates`): its pose (R_WF, p_WF), its spatial velocity Jacobian J_WF (6 x nv, rows
[w; v] of F's origin, in the world) and its spatial bias acceleration b_WF (6, [alpha; a] at
vdot = 0). :func:`evaluate` turns them into every coordinate of a hierarchy in one call, from
a table of the coordinates (kinds, frame indices, constants); what each kind computes is
documented on its class there. Float only.
"""

from __future__ import annotations

import math

import numpy as np

from drake_hds.kernel import compiled

#: Kinds of coordinate.
RELATIVE_POSITION, RELATIVE_ORIENTATION, HEADING_POSITION, HEADING_ORIENTATION = 0, 1, 2, 3
JOINT_POSITIONS, HEIGHT, LOWEST_POINT = 4, 5, 6
#: Heading axes.
HEADING, ACROSS, WORLD = 0, 1, 2
#: Columns of the integer table: frame B, frame A, frame F (facing, or -1), axes, origin on
#: top, number of points, number of joints, start of y in the task states, first row of J.
B, A, F, AXES, ON_TOP, NUM_POINTS, NUM_JOINTS, STATE, ROW = range(9)
NUM_INTS = 9
#: Columns of the float table: p_BQ (3), a rotation R (9, row-major: R_RA or R_RAh), the
#: extents of the points along A's axes (3), and rho^2 below which the heading falls back
#: (1; for LOWEST_POINT the surface's height instead).
P_BQ, ROTATION, EXTENT, FALLBACK = 0, 3, 12, 15
SURFACE_HEIGHT = FALLBACK
NUM_FLOATS = 16
#: The most points (box corners) and joints a coordinate may have.
MAX_POINTS, MAX_JOINTS = 8, 16


# Products of 3-vectors and 3 x n blocks, written out: numba's ``@`` calls BLAS, whose
# overhead (and the copy of a transposed or sliced operand) is many times the work at 3 x 3.


@compiled
def mat_vec(M, x, out):
    """out = M x for a 3 x 3 M (out must not alias x)."""
    for i in range(3):
        out[i] = M[i, 0] * x[0] + M[i, 1] * x[1] + M[i, 2] * x[2]


@compiled
def mat_t_vec(M, x, out):
    """out = M^T x for a 3 x 3 M (out must not alias x)."""
    for i in range(3):
        out[i] = M[0, i] * x[0] + M[1, i] * x[1] + M[2, i] * x[2]


@compiled
def mat_t_mat(M, X, out):
    """out = M^T X for a 3 x 3 M and a 3 x n X (out must not alias X)."""
    for j in range(X.shape[1]):
        x0, x1, x2 = X[0, j], X[1, j], X[2, j]
        for i in range(3):
            out[i, j] = M[0, i] * x0 + M[1, i] * x1 + M[2, i] * x2


@compiled
def mat_mat(M, X, out):
    """out = M X for a 3 x 3 M and a 3 x n X (out must not alias X)."""
    for j in range(X.shape[1]):
        x0, x1, x2 = X[0, j], X[1, j], X[2, j]
        for i in range(3):
            out[i, j] = M[i, 0] * x0 + M[i, 1] * x1 + M[i, 2] * x2


@compiled
def rows_vec(J, first, v, out):
    """out = J[first:first + 3] v."""
    for i in range(3):
        e = 0.0
        for j in range(v.shape[0]):
            e += J[first + i, j] * v[j]
        out[i] = e


@compiled
def dot(a, b):
    """a . b for vectors of one length."""
    e = 0.0
    for i in range(a.shape[0]):
        e += a[i] * b[i]
    return e


@compiled
def cross(a, b, out):
    """out = a x b for 3-vectors (out must alias neither)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@compiled
def quaternion_of(R, out):
    """The unit quaternion (w, x, y, z) of the rotation matrix R, with w >= 0 (the branch of
    the largest of the trace and the diagonal, for accuracy)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr >= R[0, 0] and tr >= R[1, 1] and tr >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, \
            (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, \
            (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, \
            (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, \
            (R[1, 2] + R[2, 1]) / s, 0.25 * s
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        norm = -norm
    out[0], out[1], out[2], out[3] = w / norm, x / norm, y / norm, z / norm


@compiled
def point_kinematics(R_B, p_B, J_B, b_B, p_BQ, v, p_Q, J_Q, a_Q):
    """Position, translational Jacobian (3 x nv) and bias acceleration of the point Q of
    frame B (offset p_BQ in B): p_WQ = p_WB + r, J_vQ = J_vB - [r]x J_wB, a_Q = a_B +
    alpha_B x r + w_B x (w_B x r), r = R_WB p_BQ, w_B = J_wB v."""
    nv = J_B.shape[1]
    r = np.empty(3)
    mat_vec(R_B, p_BQ, r)
    for i in range(3):
        p_Q[i] = p_B[i] + r[i]
    w = np.empty(3)
    rows_vec(J_B, 0, v, w)
    for j in range(nv):
        wx, wy, wz = J_B[0, j], J_B[1, j], J_B[2, j]
        J_Q[0, j] = J_B[3, j] + (wy * r[2] - wz * r[1])
        J_Q[1, j] = J_B[4, j] + (wz * r[0] - wx * r[2])
        J_Q[2, j] = J_B[5, j] + (wx * r[1] - wy * r[0])
    wr, alpha_r, wwr = np.empty(3), np.empty(3), np.empty(3)
    cross(w, r, wr)
    cross(b_B[:3], r, alpha_r)
    cross(w, wr, wwr)
    for i in range(3):
        a_Q[i] = b_B[3 + i] + alpha_r[i] + wwr[i]


@compiled
def relative_position(R_B, p_B, J_B, b_B, R_A, p_A, J_A, b_A, p_BQ, v, y, J, bias):
    """y = p_AQ_A = R_AW (p_WQ - p_WA); J = R_AW (J_vQ - J_vA + [d]x J_wA), d = p_WQ - p_WA;
    Jdot v = R_AW [a_Q - a_A - alpha_A x d - 2 w_A x ddot + w_A x (w_A x d)], the
    acceleration of Q measured in A at vdot = 0 (MultibodyPlant's
    CalcBiasTranslationalAcceleration(B, p_BQ, A, A))."""
    nv = J_B.shape[1]
    p_Q = np.empty(3)
    J_Q = np.empty((3, nv))
    a_Q = np.empty(3)
    point_kinematics(R_B, p_B, J_B, b_B, p_BQ, v, p_Q, J_Q, a_Q)
    d = np.empty(3)
    for i in range(3):
        d[i] = p_Q[i] - p_A[i]
    mat_t_vec(R_A, d, y)
    rel = np.empty((3, nv))
    for j in range(nv):
        wx, wy, wz = J_A[0, j], J_A[1, j], J_A[2, j]
        rel[0, j] = J_Q[0, j] - J_A[3, j] + d[1] * wz - d[2] * wy
        rel[1, j] = J_Q[1, j] - J_A[4, j] + d[2] * wx - d[0] * wz
        rel[2, j] = J_Q[2, j] - J_A[5, j] + d[0] * wy - d[1] * wx
    mat_t_mat(R_A, rel, J)
    w_A, v_Q, v_A = np.empty(3), np.empty(3), np.empty(3)
    rows_vec(J_A, 0, v, w_A)
    rows_vec(J_Q, 0, v, v_Q)
    rows_vec(J_A, 3, v, v_A)
    ddot = v_Q - v_A
    t1, t2, t3, t4 = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    cross(b_A[:3], d, t1)
    cross(w_A, ddot, t2)
    cross(w_A, d, t3)
    cross(w_A, t3, t4)
    acc = np.empty(3)
    for i in range(3):
        acc[i] = a_Q[i] - b_A[3 + i] - t1[i] - 2.0 * t2[i] + t4[i]
    mat_t_vec(R_A, acc, bias)


@compiled
def relative_orientation(R_B, J_B, b_B, R_A, J_A, b_A, R_RA, v, y, J, bias):
    """y = quaternion of R_RB = R_RA R_AW R_WB (w >= 0); J = R_RA R_AW (J_wB - J_wA);
    Jdot v = R_RA R_AW [alpha_B - alpha_A - w_A x (w_B - w_A)]."""
    nv = J_B.shape[1]
    R_RW = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R_RW[i, j] = R_RA[i, 0] * R_A[j, 0] + R_RA[i, 1] * R_A[j, 1] + R_RA[i, 2] * R_A[j, 2]
    R_RB = np.empty((3, 3))
    mat_mat(R_RW, R_B, R_RB)
    quaternion_of(R_RB, y)
    dJ = np.empty((3, nv))
    for i in range(3):
        for j in range(nv):
            dJ[i, j] = J_B[i, j] - J_A[i, j]
    mat_mat(R_RW, dJ, J)
    w_A, w_B, t = np.empty(3), np.empty(3), np.empty(3)
    rows_vec(J_A, 0, v, w_A)
    rows_vec(J_B, 0, v, w_B)
    cross(w_A, w_B - w_A, t)
    acc = np.empty(3)
    for i in range(3):
        acc[i] = b_B[i] - b_A[i] - t[i]
    mat_vec(R_RW, acc, bias)


@compiled
def heading_axes(R_A, p_A, p_F, axes, extent, fallback_rho2, J_A, R_WAh, J_psi):
    """The heading frame Ah of A (see PositionInHeadingFrame): R_WAh into ``R_WAh`` and the
    heading rate's Jacobian J_psi (nv) into ``J_psi``; returns whether the heading turns
    (False for world axes, whose J_psi is 0).

    ``heading``: x_W = A's x axis, or where it is within the fallback angle of the vertical
    A's y axis with psi less 90 deg; ``across``: of A's two axes nearest the horizontal, the
    one along which the points span less, signed so that e_z x x_W points towards F.
    psidot = w_z - x_z (x_x w_x + x_y w_y) / rho^2 for x turning with w = w_WA."""
    nv = J_A.shape[1]
    if axes == WORLD:
        R_WAh[:, :] = np.eye(3)
        J_psi[:] = 0.0
        return False
    turned = False
    if axes == HEADING:
        x = R_A[:, 0].copy()
        if x[0] * x[0] + x[1] * x[1] < fallback_rho2:
            x = R_A[:, 1].copy()
            turned = True
    else:
        vertical = np.abs(R_A[2])
        up = 0
        for i in range(1, 3):
            if vertical[i] > vertical[up]:
                up = i
        j = 1 if up == 0 else 0
        k = 2 if up != 2 else 1
        x = R_A[:, j].copy() if extent[j] <= extent[k] else R_A[:, k].copy()
        d0, d1 = p_F[0] - p_A[0], p_F[1] - p_A[1]
        if -x[1] * d0 + x[0] * d1 < 0.0:
            x = -x
    rho2 = x[0] * x[0] + x[1] * x[1]
    rho = math.sqrt(rho2)
    c, s = x[0] / rho, x[1] / rho
    if turned:
        c, s = s, -c
    R_WAh[0, 0], R_WAh[0, 1], R_WAh[0, 2] = c, -s, 0.0
    R_WAh[1, 0], R_WAh[1, 1], R_WAh[1, 2] = s, c, 0.0
    R_WAh[2, 0], R_WAh[2, 1], R_WAh[2, 2] = 0.0, 0.0, 1.0
    for col in range(nv):
        J_psi[col] = J_A[2, col] - x[2] * (x[0] * J_A[0, col] + x[1] * J_A[1, col]) / rho2
    return True


@compiled
def heading_position(R_B, p_B, J_B, b_B, R_A, p_A, J_A, p_F, p_BQ, axes, on_top, points,
                     extent, fallback_rho2, v, y, J, bias):
    """y = R_AhW (p_WQ - p_WO) in A's heading frame, O A's origin (raised to the highest of
    the points with ``on_top``); J = R_AhW (J_vQ - J_vO) - (e_z x y) J_psi; Jdot v =
    R_AhW a_Q (exact while the object is at rest)."""
    nv = J_B.shape[1]
    R_WAh = np.empty((3, 3))
    J_psi = np.empty(nv)
    turns = heading_axes(R_A, p_A, p_F, axes, extent, 0.0 if axes != HEADING else fallback_rho2,
                         J_A, R_WAh, J_psi)
    p_Q = np.empty(3)
    J_Q = np.empty((3, nv))
    a_Q = np.empty(3)
    point_kinematics(R_B, p_B, J_B, b_B, p_BQ, v, p_Q, J_Q, a_Q)
    p_O = p_A.copy()
    J_O = J_A[3:].copy()
    if on_top:
        # The first of equally high points, as np.argmax.
        r_best, r = np.empty(3), np.empty(3)
        mat_vec(R_A, points[0], r_best)
        for i in range(1, points.shape[0]):
            mat_vec(R_A, points[i], r)
            if r[2] > r_best[2]:
                r_best[:] = r
        p_O[2] += r_best[2]
        for col in range(nv):
            J_O[2, col] += r_best[1] * J_A[0, col] - r_best[0] * J_A[1, col]
    mat_t_vec(R_WAh, p_Q - p_O, y)
    mat_t_mat(R_WAh, J_Q - J_O, J)
    if turns:
        for col in range(nv):
            J[0, col] += y[1] * J_psi[col]
            J[1, col] -= y[0] * J_psi[col]
    mat_t_vec(R_WAh, a_Q, bias)


@compiled
def heading_orientation(R_B, J_B, b_B, R_A, p_A, J_A, p_F, R_RAh, axes, extent,
                        fallback_rho2, y, J, bias):
    """y = quaternion of R_RB = R_RAh R_AhW R_WB (w >= 0); J = R_RAh (R_AhW J_wB - e_z J_psi);
    Jdot v = R_RAh R_AhW alpha_B (exact while the object is at rest)."""
    nv = J_B.shape[1]
    R_WAh = np.empty((3, 3))
    J_psi = np.empty(nv)
    heading_axes(R_A, p_A, p_F, axes, extent, 0.0 if axes != HEADING else fallback_rho2,
                 J_A, R_WAh, J_psi)
    R_AhB, R_RB = np.empty((3, 3)), np.empty((3, 3))
    mat_t_mat(R_WAh, R_B, R_AhB)
    mat_mat(R_RAh, R_AhB, R_RB)
    quaternion_of(R_RB, y)
    turned = np.empty((3, nv))
    mat_t_mat(R_WAh, J_B[:3], turned)
    for col in range(nv):
        turned[2, col] -= J_psi[col]
    mat_mat(R_RAh, turned, J)
    alpha = np.empty(3)
    mat_t_vec(R_WAh, b_B[:3], alpha)
    mat_vec(R_RAh, alpha, bias)


@compiled
def evaluate(kinds, ints, floats, points, joints, R, p, Jf, bf, q, v, states, J_out, bias_out):
    """Every coordinate of the table into ``states`` ([y; ydot] each, at its start),
    ``J_out`` and ``bias_out`` (its rows). ``joints`` (C, 2, max joints): q and v indices of
    a JOINT_POSITIONS coordinate's joints."""
    nv = v.shape[0]
    for c in range(kinds.shape[0]):
        kind = kinds[c]
        b, a, f = ints[c, B], ints[c, A], ints[c, F]
        s0, r0 = ints[c, STATE], ints[c, ROW]
        if kind == JOINT_POSITIONS:
            n = ints[c, NUM_JOINTS]
            for i in range(n):
                states[s0 + i] = q[joints[c, 0, i]]
                states[s0 + n + i] = v[joints[c, 1, i]]
                J_out[r0 + i, :] = 0.0
                J_out[r0 + i, joints[c, 1, i]] = 1.0
                bias_out[r0 + i] = 0.0
            continue
        R_RX = floats[c, ROTATION:ROTATION + 9].reshape(3, 3)
        p_BQ = floats[c, P_BQ:P_BQ + 3].copy()
        if kind == RELATIVE_ORIENTATION or kind == HEADING_ORIENTATION:
            y = np.empty(4)
            J = np.empty((3, nv))
            bias = np.empty(3)
            if kind == RELATIVE_ORIENTATION:
                relative_orientation(R[b], Jf[b], bf[b], R[a], Jf[a], bf[a], R_RX, v, y, J,
                                     bias)
            else:
                heading_orientation(R[b], Jf[b], bf[b], R[a], p[a], Jf[a],
                                    p[f] if f >= 0 else p[a], R_RX, ints[c, AXES],
                                    floats[c, EXTENT:EXTENT + 3], floats[c, FALLBACK], y, J,
                                    bias)
            states[s0:s0 + 4] = y
            rows_vec(J, 0, v, states[s0 + 4:s0 + 7])
            J_out[r0:r0 + 3] = J
            bias_out[r0:r0 + 3] = bias
            continue
        y = np.empty(3)
        J = np.empty((3, nv))
        bias = np.empty(3)
        if kind == LOWEST_POINT:
            # The lowest of the points of B (the first of equally low ones, as np.argmin).
            pts = points[c, :ints[c, NUM_POINTS]]
            lowest = 0
            R_b = R[b]
            z_lowest = p[b][2] + R_b[2, 0] * pts[0, 0] + R_b[2, 1] * pts[0, 1] + \
                R_b[2, 2] * pts[0, 2]
            for i in range(1, pts.shape[0]):
                z = p[b][2] + R_b[2, 0] * pts[i, 0] + R_b[2, 1] * pts[i, 1] + \
                    R_b[2, 2] * pts[i, 2]
                if z < z_lowest:
                    lowest, z_lowest = i, z
            point_kinematics(R[b], p[b], Jf[b], bf[b], pts[lowest].copy(), v, y, J, bias)
            states[s0] = y[2] - floats[c, SURFACE_HEIGHT]
            states[s0 + 1] = dot(J[2], v)
            J_out[r0] = J[2]
            bias_out[r0] = bias[2]
            continue
        if kind == HEADING_POSITION:
            heading_position(R[b], p[b], Jf[b], bf[b], R[a], p[a], Jf[a],
                             p[f] if f >= 0 else p[a], p_BQ, ints[c, AXES], ints[c, ON_TOP],
                             points[c, :ints[c, NUM_POINTS]], floats[c, EXTENT:EXTENT + 3],
                             floats[c, FALLBACK], v, y, J, bias)
        else:
            relative_position(R[b], p[b], Jf[b], bf[b], R[a], p[a], Jf[a], bf[a], p_BQ, v, y,
                              J, bias)
        if kind == HEIGHT:
            states[s0] = y[2]
            states[s0 + 1] = dot(J[2], v)
            J_out[r0] = J[2]
            bias_out[r0] = bias[2]
        else:
            states[s0:s0 + 3] = y
            rows_vec(J, 0, v, states[s0 + 3:s0 + 6])
            J_out[r0:r0 + 3] = J
            bias_out[r0:r0 + 3] = bias
