"""Task-space inverse dynamics with activation-weighted blending (paper Eq. 2).

    T = M(q) [ J# (a_y - Jdot qdot) - N xi ] + h(q, qdot) + g(q)
    J# = (J^T W_y J + lambda I)^-1 J^T W_y
    a_y = -k (ydot_curr - ydot_des)

See :class:`TaskSpaceInverseDynamics` for the choices this implementation makes (blending
weights, null-space projector, hand part) and :func:`AddTaskSpaceController` for wiring.

Long because the controller is one class of about 550 lines (its ports, the calc of Eq. 2,
the hand's part), and the merged variant the hierarchy uses is a subclass that works on its
private row layout and input checks (``_used_rows``, ``_fail_input``, ...); split, the
subclass would reach into another module's private state.
"""


import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint, MultibodyForces
from pydrake.systems.framework import (
    Context,
    DiagramBuilder,
    InputPort,
    LeafSystem,
    OutputPort,
)

import drake_hds.control.kernels as kernels
from drake_hds.errors import SimulationDivergedError
from drake_hds.instrument import callback
from drake_hds.primitives.task_coordinates import CoordinateEvaluator, TaskCoordinate

#: Blending laws for the row weights of W_y; see :func:`blending_weights`.
BLENDINGS = ("rcs", "paper")


def _fail(key: str, expected: str, got) -> None:
    raise ValueError(f"TaskSpaceControllerConfig.{key}: expected {expected}, got {got!r}")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass
class TaskSpaceControllerConfig:
    """Gains and numerical parameters of :class:`TaskSpaceInverseDynamics`.

    Attributes:
        task_gain: k of a_y = -k (ydot_curr - ydot_des), 1/s, for every task not listed in
            ``task_gains``.
        task_gains: per-task k (1/s), keyed by task name.
        regularization: lambda of J# (units of J^2: m^2 for positions, 1 for angles).
        null_space_regularization: lambda_N of the null-space projector N (same units), much
            smaller than ``regularization`` so that N removes the active task directions to
            within lambda_N / sigma^2 (see :class:`TaskSpaceInverseDynamics`).
        blending: ``"rcs"`` (default) or ``"paper"``, the row weights of W_y as a function
            of the activation; see :func:`blending_weights`.
        joint_damping: d in xi = d qdot + ..., 1/s: damping of the null-space motion.
        joint_limit_gain: k_l in xi, 1/s^2: gain of the joint-limit barrier gradient that
            pushes a joint inside the limit zone back out of it.
        joint_limit_margin: width m (rad, or m for prismatic joints) of the zone inside each
            position limit where the joint-limit gradient acts.
        posture_gain: k_q in xi, 1/s^2: the pull of the arm towards its ``posture`` (the
            constructor's argument; without one there is none) in the tasks' null space,
            scaled by 1 - a_arm (the largest activation of an arm task). With no task active
            the null space is everything, and the arm returns to the posture (critically
            damped for k_q = d^2 / 4, the default 25 with d = 10).
        hand_joint_inertia: I_h (kg m^2), the diagonal virtual inertia that replaces the
            hand's own inertia in the hand part (see :class:`TaskSpaceInverseDynamics`).
        joint_velocity_gain: k_v, 1/s, of the arm's velocity limits: each arm joint's
            acceleration is clipped to k_v (s v_min - v) .. k_v (s v_max - v), with s
            ``joint_velocity_limit_scale`` and v_min, v_max the joint's velocity limits in
            the plant (see :class:`TaskSpaceInverseDynamics`). 0 (the default) leaves the
            velocities free.
        joint_velocity_limit_scale: s, the factor on the plant's velocity limits that the
            clipping above keeps (> 0).
        followed_angular_speed: omega_f, rad/s, and
        followed_linear_speed: v_f, m/s: the fastest motion of a free body (the object) that
            the tasks relative to it follow. Above either, the controller sees the body's
            velocity scaled down to it (see :class:`TaskSpaceInverseDynamics`). ``inf``
            follows any motion. Defaults 3 rad/s and 1 m/s.
    """

    task_gain: float = 20.0
    task_gains: dict[str, float] = field(default_factory=dict)
    regularization: float = 1e-4
    null_space_regularization: float = 1e-10
    blending: str = "rcs"
    joint_damping: float = 10.0
    joint_limit_gain: float = 100.0
    joint_limit_margin: float = 0.3
    posture_gain: float = 25.0
    hand_joint_inertia: float = 0.01
    joint_velocity_gain: float = 0.0
    joint_velocity_limit_scale: float = 1.0
    followed_angular_speed: float = 3.0
    followed_linear_speed: float = 1.0

    def validate(self) -> None:
        """Raises ValueError naming the first field that is not as documented."""
        for key in (
            "task_gain",
            "regularization",
            "null_space_regularization",
            "joint_limit_margin",
            "hand_joint_inertia",
            "joint_velocity_limit_scale",
        ):
            value = getattr(self, key)
            if not _is_number(value) or not math.isfinite(value) or value <= 0:
                _fail(key, "a finite number > 0", value)
        for key in ("joint_damping", "joint_limit_gain", "joint_velocity_gain",
                    "posture_gain"):
            value = getattr(self, key)
            if not _is_number(value) or not math.isfinite(value) or value < 0:
                _fail(key, "a finite number >= 0", value)
        for key in ("followed_angular_speed", "followed_linear_speed"):
            value = getattr(self, key)
            if not _is_number(value) or math.isnan(value) or value <= 0:
                _fail(key, "a number > 0 (or inf)", value)
        if not isinstance(self.task_gains, Mapping):
            _fail("task_gains", "a mapping from task name to gain", self.task_gains)
        for name, value in self.task_gains.items():
            if not _is_number(value) or not math.isfinite(value) or value <= 0:
                _fail(f"task_gains[{name!r}]", "a finite number > 0", value)
        if self.null_space_regularization > self.regularization:
            _fail(
                "null_space_regularization",
                f"a value <= regularization ({self.regularization})",
                self.null_space_regularization,
            )
        if self.blending not in BLENDINGS:
            _fail("blending", f"one of {BLENDINGS}", self.blending)


def blending_weights(
    activation: np.ndarray, row_norm_sq: np.ndarray, lambda0: float, blending: str
) -> np.ndarray:
    """Row weights w of W_y for per-row activations a in [0, 1].

    ``"paper"``: w = a, the activation itself as the paper describes.

    ``"rcs"``: the blending of HRI-EU's Rcs library (IkSolverRMR::computeBlendingMatrix),
    with its two parts fused as there, w = a w2 + (1 - a) w1, where
    w1 = lambda0 a / (|J_i|^2 (1 - a)) and w2 = (0.01 lambda0)^(1 - a). The factor (1 - a)
    cancels, so this is evaluated as

        w = a (0.01 lambda0)^(1 - a) + lambda0 a / |J_i|^2,

    which is also continuous at a = 1 (Rcs special-cases a = 1 to w = 1, a jump of
    lambda0 / |J_i|^2). The first part makes the weight rise geometrically from 0.01 lambda0
    to 1, the second makes an isolated row's share w |J_i|^2 / (w |J_i|^2 + lambda0) of the
    task rise about linearly with a while the first part is small. At a = 0 both parts are 0,
    as in Rcs, which drops rows of activation 0. (The controller's kernel,
    :func:`drake_hds.control.kernels.blending_weight`, evaluates the same per row.)

    Args:
        activation: (m,) per-row activations.
        row_norm_sq: (m,) squared norms |J_i|^2 of the Jacobian rows (floored at 1e-12).
        lambda0: the regularization that the weights are scaled for.
        blending: ``"rcs"`` or ``"paper"``.
    """
    if blending not in BLENDINGS:
        raise ValueError(f"blending: expected one of {BLENDINGS}, got {blending!r}")
    code = kernels.PAPER if blending == "paper" else kernels.RCS
    return np.array([kernels.blending_weight(float(a), float(n2), float(lambda0), code)
                     for a, n2 in zip(np.asarray(activation, dtype=float),
                                      np.asarray(row_norm_sq, dtype=float), strict=True)])


class TaskSpaceInverseDynamics(LeafSystem):
    """Joint torques from activation-weighted task commands (paper Eq. 2).

    .. pydrake_system::

        name: TaskSpaceInverseDynamics
        input_ports:
        - plant_state
        - <task>.task_command (one per task)
        - <task>.activation (one per task)
        output_ports:
        - actuation
        - generalized_force
        - saturation
        - acceleration

    Ports:

    - ``plant_state`` (nq + nv): the plant's state [q; v] (its ``state`` output).
    - ``<task>.task_command`` (num_ydot of the task): ydot_des, the desired task velocity (an
      MP's ``task_command``, Eq. 1).
    - ``<task>.activation`` (1): a in [0, 1], the activation of the MP that commands the
      task (an MP's ``command_weight``); it sets the task's rows of W_y.
    - ``actuation`` (plant.num_actuated_dofs()): the saturated torques, in the order of the
      plant's ``actuation`` input port, to which it connects. Actuators of joints that are
      not controlled here get 0.
    - ``generalized_force`` (nv): B u, the same torques as generalized forces (for logging;
      do not also feed it to the plant's ``applied_generalized_force``).
    - ``saturation`` (plant.num_actuated_dofs()): T - clip(T), how far each commanded torque
      exceeded its actuator's effort limit (0 when not saturated), N m.
    - ``acceleration`` (arm joints + hand joints): vdot_R, the controlled joints' desired
      accelerations from which the torques are computed (what a kinematic model of the
      robot integrates).

    All outputs depend on the inputs only (no state); with a discrete plant, whose ``state``
    output has no direct feedthrough, there is no algebraic loop.

    **Equation.** The controlled velocities v_R are those of ``arm_joints`` and
    ``hand_joints`` (the robot). Joints that the plant couples to a controlled one
    (``couplings``: the BarrettHand's distal joints and second spread joint) move as
    v = G v_R, G (nv x n_R) holding 1 for each controlled joint and the ratio for each
    follower. The object's free-body velocities are in v too but are not controllable: the
    controller uses the robot's columns of each task Jacobian, J_i G, and the robot's rows of
    M, h and g, mapped onto the controlled joints by G^T (virtual work, so the actuated joint
    also carries its followers' weight). Per task i with Jacobian J_i (num_ydot_i x nv), bias
    (Jdot v)_i, command ydot_des_i and activation a_i:

        a_y,i   = -k_i (J_i v - ydot_des_i)
        vdot_R  = J# (a_y - Jdot v) - N xi         (J = stacked J_i G)
        T_R     = G^T (M[:, arm] vdot_arm + h + g) + I_h vdot_hand

    h + g is what MultibodyPlant's inverse dynamics returns at vdot = 0 with the force
    elements applied: Coriolis, centrifugal and gyroscopic terms, minus gravity, minus joint
    damping and springs. Contact forces and the object's acceleration are not modelled: a
    task relative to a moving object sees the object's motion through ydot_curr only.

    **Null space.** xi = d v_R + k_l grad H + k_q (1 - a_arm) (q_arm - q_posture), where H
    is a barrier potential in the zone of width m (``joint_limit_margin``) inside each
    position limit l, u and 0 between:
    grad_j = m s / (1 - s) with s = (q_j - (u_j - m)) / m near the upper limit (and with the
    opposite sign near the lower one), continued linearly beyond s = 0.95
    (:func:`drake_hds.control.kernels.limit_barrier_gradient`). A joint entering the zone
    meets a push back that starts at zero and grows steeply towards the limit. With m = 0.3
    rad a constant drive tau is balanced statically 0.05 rad inside the limit when
    tau = M_jj k_l 5 m; a drive that has built up speed before the zone overshoots further,
    so the usable drive is
    smaller (on the WAM, from rest: 8 N m on J4, 20 N m on J2, 0.1 N m on J7 stop at least
    0.05 rad inside; 0.2 N m on J7 does not). The push is an acceleration, scaled by M:
    light distal joints get little torque. Limits that are infinite are ignored. xi is
    projected through
    N = I - J#_N J, where J#_N is J# with lambda_N << lambda. The paper writes N with the same
    J# as the task term; with lambda > 0 that N leaks lambda / (sigma^2 + lambda) of xi into
    the task directions (1e-2 for lambda = 1e-4 and a 0.1 m singular value), which would
    disturb the tasks. With lambda_N = 1e-10 the leak is below 1e-8. Joint-limit avoidance
    acts in the null space only: a task that itself drives a joint into its limit wins.
    The posture term (``posture``, ``posture_gain`` k_q; arm joints only) pulls the arm
    towards a rest posture, the ready posture in the skill hierarchy, scaled by 1 - a_arm,
    a_arm the largest activation of a task row that moves the arm: with no arm task active
    (every skill off) the arm returns to rest, and while one is active the tasks and the
    limit barrier resolve the redundancy alone. (Pulled towards the ready posture at full
    gain during a reach, the elbow's self-motion drove J2 to within 0.03 rad of its limit at
    an upright pose of ``benchmarks/bench_workspace.py`` that it otherwise grasps.)

    **Blending.** W_y = diag(w(a)) (:func:`blending_weights`, same law for J# with lambda
    and for N with lambda_N). With the paper's w = a, J# is continuous in a for lambda > 0,
    but a row's share w s^2 / (w s^2 + lambda) of its task reaches 1/2 at a = lambda / s^2
    (1e-3 for lambda = 1e-4, s^2 = 0.1): practically the whole task switches on within the
    first per mille of activation, and for N (lambda_N = 1e-10) within 1e-9. The Rcs law
    spreads that switch over the activation range: its geometric part w = (0.01 lambda)^(1-a)
    moves the half-share point to the middle of [0, 1], and its inner-product part makes the
    share grow about linearly from a = 0. This implementation therefore uses the Rcs law
    (``blending: rcs``, the default) and keeps w(0) = 0 exactly, so that an inactive task has
    no effect at all. ``benchmarks/bench_controller.py`` prints the largest torque jump per
    1e-3 of activation for both laws.

    **Hand.** The hand's actuated joints (``hand_joints``, for the BarrettHand the spread and
    three flexion joints; their coupled distal joints follow through the plant's coupler
    constraints) take part in the same J#, N and xi: a finger task is a
    :class:`~drake_hds.primitives.task_coordinates.JointPositions` coordinate on them and
    gets its own rows of W_y. Their torques are a clearly separated joint-space part: the
    hand's real inertia (a few 1e-4 kg m^2) would turn a finger velocity error into a
    negligible torque, so that a finger blocked by the object would not squeeze it. The hand
    part uses a diagonal virtual inertia I_h (``hand_joint_inertia``) in place of M[hand,
    hand]: a finger blocked with velocity error e squeezes with I_h k e, plus gravity
    compensation at the actuated joints (through G^T, including the coupled links). The
    torque is applied explicitly by a discrete plant, so I_h k dt must stay
    well below twice the finger's own inertia (for the BarrettHand, I_h = 0.01 kg m^2 with
    k = 20 1/s at dt = 1 ms is stable). The arm rows do not see the hand's virtual
    acceleration; the hand rows include M[hand, arm] vdot_arm.

    **Limits.** T is clipped to each actuator's effort limit; ``saturation`` reports T - clip(T).
    With ``joint_velocity_gain`` k_v > 0, each arm joint's vdot is first clipped to
    k_v (s v_min - v) .. k_v (s v_max - v) (s: ``joint_velocity_limit_scale``), so that a joint
    approaching s times its velocity limit slows to it within about 1/k_v, and one above it is
    brought back. A task relative to an object that moves fast (a book falling at 10 rad/s
    during a reach) otherwise drives the arm as fast as the effort limits allow. The clip acts
    per joint, so while it acts the task is not tracked exactly. The hand's joints are not
    clipped: their acceleration is a squeeze through ``hand_joint_inertia``, not a motion. The
    WAM model's velocity limits are tool defaults, not Barrett's numbers, and the shipped
    skills exceed them: in ``undisturbed``, J7 turns at 2.3 times its limit in the reach and at
    3.4 times in the lift; the start of Slide-Push at the far corner of the flat workspace,
    where the elbow is nearly straight, drives J7 at 2.6 times. So the limits are off by
    default.

    **Followed object speed.** A task relative to a free body (the book) sees the body's
    motion through J v and Jdot v, so the arm follows whatever the body does. When the body's
    angular speed |w| exceeds ``followed_angular_speed`` or its linear speed |v| (of its
    origin) exceeds ``followed_linear_speed``, the controller evaluates J v and Jdot v with
    the body's velocity [w; v] scaled by min(omega_f / |w|, v_f / |v|), a twist in the same
    direction at the fastest speed that it follows; its pose and the robot's state are not
    changed. The primitives still see the true task velocities. Below both bounds nothing
    changes. In the shipped scenarios the book moves at most at 2.1 rad/s and 0.6 m/s while
    it is pushed or carried, but a tipped book turns at up to 20 rad/s and hits the table at
    2 m/s: followed in full, the reach then whips the arm (J7 at 30 times its velocity limit)
    into its joint limits before the tipped book's skill is switched off. Bounds of 3 rad/s
    and 1 m/s, about the fastest that the primitives move the hand themselves (Slide-Approach
    turns it at up to 3 rad/s, Pre-Grasp moves it at up to 0.7 m/s), stop that whip; they
    are the defaults. (With them, a coordinator that switches soon after the fall starts
    Slide-Approach with the arm still near the reach pose; Slide-Approach therefore turns the
    hand faster than it moves it, so that no finger hangs at table height as the hand comes
    from beside the book. docs/grasp_box.md gives the numbers.)

    **Evaluation.** The acceleration is one compiled kernel
    (:func:`drake_hds.control.kernels.desired_acceleration`: the merged rows, the two SVDs, the
    null-space term and the velocity clip); the torques are the plant's inverse dynamics. Each
    output computes what it needs from the inputs in one callback (``actuation``: the
    acceleration and the torques), so the per-step path costs one callback. The system
    evaluates the plant on a scratch context that it holds; it carries no state (it is
    overwritten from ``plant_state`` on every evaluation) and has the plant's default
    parameters. Scalar type: float only.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        arm_joints: Sequence[Joint],
        hand_joints: Sequence[Joint] = (),
        couplings: Sequence[tuple[Joint, Joint, float]] = (),
        tasks: Sequence[TaskCoordinate],
        config: TaskSpaceControllerConfig | None = None,
        posture: Sequence[float] | None = None,
    ):
        """Declares the ports.

        Args:
            plant: the finalized plant (the system holds a reference and a scratch context).
            arm_joints: the joints controlled by Eq. 2 with the plant's inertia.
            hand_joints: the actuated hand joints (virtual inertia, see the class docstring).
            couplings: (follower, leader, ratio) for joints that the plant couples to a
                controlled one, q_follower = ratio q_leader (+ offset), such as the
                BarrettHand's distal joints; the follower must not be controlled itself.
            tasks: the task coordinates, with distinct names (each gets two input ports).
            config: gains; the default TaskSpaceControllerConfig() if None. Not modified.
            posture: (len(arm_joints),) the arm joints' rest positions that the null space
                pulls towards with ``config.posture_gain``; None: no pull.

        Raises:
            ValueError: naming the argument or config key that is not as expected.
        """
        super().__init__()
        config = TaskSpaceControllerConfig() if config is None else config
        if not isinstance(config, TaskSpaceControllerConfig):
            raise ValueError(
                f"TaskSpaceInverseDynamics.config: expected a TaskSpaceControllerConfig, "
                f"got {config!r}"
            )
        config.validate()
        if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
            raise ValueError(
                f"TaskSpaceInverseDynamics.plant: expected a finalized MultibodyPlant, "
                f"got {plant!r}"
            )
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._forces = MultibodyForces(plant)
        nv = plant.num_velocities()
        self._nq = plant.num_positions()
        self._nv = nv

        arm_joints = list(arm_joints)
        hand_joints = list(hand_joints)
        if not arm_joints and not hand_joints:
            raise ValueError("TaskSpaceInverseDynamics.arm_joints: expected at least one joint")
        joint_actuator = {}
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            joint_actuator[int(actuator.joint().index())] = actuator
        v_index, q_index, u_index, limit = [], [], [], []
        lower, upper, v_lower, v_upper = [], [], [], []
        for key, joints in (("arm_joints", arm_joints), ("hand_joints", hand_joints)):
            for joint in joints:
                if not isinstance(joint, Joint) or joint.GetParentPlant() is not plant:
                    raise ValueError(
                        f"TaskSpaceInverseDynamics.{key}: expected joints of the plant, "
                        f"got {joint!r}"
                    )
                if joint.num_velocities() != 1 or joint.num_positions() != 1:
                    raise ValueError(
                        f"TaskSpaceInverseDynamics.{key}: expected single-DoF joints, joint "
                        f"'{joint.name()}' has {joint.num_velocities()} velocities"
                    )
                actuator = joint_actuator.get(int(joint.index()))
                if actuator is None:
                    raise ValueError(
                        f"TaskSpaceInverseDynamics.{key}: joint '{joint.name()}' has no actuator"
                    )
                v_index.append(joint.velocity_start())
                q_index.append(joint.position_start())
                u_index.append(actuator.input_start())
                limit.append(actuator.effort_limit())
                lower.append(joint.position_lower_limits()[0])
                upper.append(joint.position_upper_limits()[0])
                v_lower.append(joint.velocity_lower_limits()[0])
                v_upper.append(joint.velocity_upper_limits()[0])
        if len(set(v_index)) != len(v_index):
            raise ValueError("TaskSpaceInverseDynamics.arm_joints: a joint is listed twice")
        self._v_R = np.array(v_index, dtype=int)
        self._q_R = np.array(q_index, dtype=int)
        self._u_R = np.array(u_index, dtype=int)
        self._effort_limit = np.array(limit, dtype=float)
        self._q_lower = np.array(lower, dtype=float)
        self._q_upper = np.array(upper, dtype=float)
        self._v_lower = np.array(v_lower, dtype=float)
        self._v_upper = np.array(v_upper, dtype=float)
        # The joint-limit zones that exist (infinite limits have none), precomputed.
        m = float(config.joint_limit_margin)
        self._upper_index = np.flatnonzero(np.isfinite(self._q_upper))
        self._lower_index = np.flatnonzero(np.isfinite(self._q_lower))
        self._upper_zone_start = self._q_upper[self._upper_index] - m
        self._lower_zone_start = self._q_lower[self._lower_index] + m
        self._n_arm = len(arm_joints)
        self._n_R = len(v_index)
        # The posture target per controlled joint; NaN where none (the hand, or no posture).
        self._q_posture = np.full(self._n_R, np.nan)
        if posture is not None:
            posture = np.asarray(posture, dtype=float)
            if posture.shape != (self._n_arm,) or not np.isfinite(posture).all():
                raise ValueError(
                    f"TaskSpaceInverseDynamics.posture: expected {self._n_arm} finite joint "
                    f"positions (one per arm joint), got {posture!r}")
            self._q_posture[:self._n_arm] = posture
        # G (nv x n_R): v = G v_R on the robot, with coupled joints following their leaders.
        self._G = np.zeros((nv, self._n_R))
        self._G[self._v_R, np.arange(self._n_R)] = 1.0
        column = {int(v): i for i, v in enumerate(self._v_R)}
        followers = set()
        for coupling in couplings:
            try:
                follower, leader, ratio = coupling
                ratio = float(ratio)
            except (TypeError, ValueError):
                raise ValueError(
                    f"TaskSpaceInverseDynamics.couplings: expected (follower joint, leader "
                    f"joint, ratio) triples, got {coupling!r}"
                ) from None
            for joint in (follower, leader):
                if (
                    not isinstance(joint, Joint)
                    or joint.GetParentPlant() is not plant
                    or joint.num_velocities() != 1
                ):
                    raise ValueError(
                        f"TaskSpaceInverseDynamics.couplings: expected single-DoF joints of "
                        f"the plant, got {joint!r}"
                    )
            if leader.velocity_start() not in column:
                raise ValueError(
                    f"TaskSpaceInverseDynamics.couplings: leader joint '{leader.name()}' is "
                    f"not a controlled joint"
                )
            if follower.velocity_start() in column or follower.velocity_start() in followers:
                raise ValueError(
                    f"TaskSpaceInverseDynamics.couplings: follower joint '{follower.name()}' "
                    f"is controlled or coupled twice"
                )
            if not math.isfinite(ratio):
                raise ValueError(
                    f"TaskSpaceInverseDynamics.couplings: the ratio of '{follower.name()}' "
                    f"must be finite, got {ratio!r}"
                )
            followers.add(follower.velocity_start())
            self._G[follower.velocity_start(), column[leader.velocity_start()]] = ratio
        # The free bodies' velocity starts in v ([w_WB; v_WB], expressed in the world), if
        # a followed speed is bounded (else there is nothing to scale).
        bounded = math.isfinite(config.followed_angular_speed) or math.isfinite(
            config.followed_linear_speed)
        self._free_v = np.array(
            sorted(plant.get_body(b).floating_velocities_start_in_v()
                   for b in plant.GetFloatingBaseBodies()) if bounded else [],
            dtype=int,
        )
        self._free_v = self._free_v.astype(np.int64)
        # The squared bounds, for the kernel's per-call test.
        self._followed_w2 = config.followed_angular_speed ** 2
        self._followed_u2 = config.followed_linear_speed ** 2
        self._nu = plant.num_actuated_dofs()
        self._B = plant.MakeActuationMatrix()
        self._config = config
        self._I_h = float(config.hand_joint_inertia)

        tasks = list(tasks)
        names = []
        for task in tasks:
            if not isinstance(task, TaskCoordinate):
                raise ValueError(
                    f"TaskSpaceInverseDynamics.tasks: expected TaskCoordinate objects, got {task!r}"
                )
            names.append(task.name)
        if len(set(names)) != len(names):
            raise ValueError(
                f"TaskSpaceInverseDynamics.tasks: expected distinct names, got {names}"
            )
        unknown = sorted(set(config.task_gains) - set(names))
        if unknown:
            raise ValueError(
                f"TaskSpaceControllerConfig.task_gains: unknown task(s) {unknown}; the tasks "
                f"are {names}"
            )
        self._tasks = tasks
        self._gains = [float(config.task_gains.get(t.name, config.task_gain)) for t in tasks]
        self._row_gain = (
            np.concatenate(
                [np.full(t.num_ydot, g) for t, g in zip(tasks, self._gains, strict=True)]
            )
            if tasks
            else np.zeros(0)
        )

        self._plant_state = self.DeclareVectorInputPort(name="plant_state", size=self._nq + nv)
        self._declare_task_inputs(tasks)
        self._blending = kernels.PAPER if config.blending == "paper" else kernels.RCS
        n_R = self._n_R

        def output(name, size, calc):
            return self.DeclareVectorOutputPort(
                name, size, callback(self, name, calc),
                prerequisites_of_calc={self.all_input_ports_ticket()})

        self._actuation = output("actuation", self._nu, lambda context, out: out.SetFromVector(
            self.CalcTorques(context)[0]))
        self._generalized_force = output(
            "generalized_force", nv,
            lambda context, out: out.SetFromVector(self._B @ self.CalcTorques(context)[0]))

        def saturation(context, out):
            u_sat, u = self.CalcTorques(context)
            out.SetFromVector(u - u_sat)

        self._saturation = output("saturation", self._nu, saturation)
        self._acceleration = output("acceleration", n_R, lambda context, out: out.SetFromVector(
            self.CalcDesiredAcceleration(context)))

    def _declare_task_inputs(self, tasks: list[TaskCoordinate]) -> None:
        """Declares a command and an activation input per task; evaluates the tasks'
        coordinates itself, equivalent ones once (their rows merge, see
        MergedTaskSpaceInverseDynamics)."""
        self._command_ports: dict[str, InputPort] = {}
        self._activation_ports: dict[str, InputPort] = {}
        for task in tasks:
            self._command_ports[task.name] = self.DeclareVectorInputPort(
                name=f"{task.name}.task_command", size=task.num_ydot
            )
            self._activation_ports[task.name] = self.DeclareVectorInputPort(
                name=f"{task.name}.activation", size=1
            )
        unique, index = [], {}
        rows = []
        for task in tasks:
            key = task.EquivalenceKey()
            k = index.get(key) if key is not None else None
            if k is None:
                k = len(unique)
                unique.append(task)
                if key is not None:
                    index[key] = k
            rows.append(k)
        self._evaluator = CoordinateEvaluator(self._plant, unique) if unique else None
        starts = np.concatenate([[0], np.cumsum([t.num_ydot for t in unique])]).astype(int)
        self._merged_row = (np.concatenate([np.arange(starts[k], starts[k + 1]) for k in rows])
                            if rows else np.zeros(0, dtype=int)).astype(np.int64)
        self._row_sizes = np.array([t.num_ydot for t in tasks], dtype=int)
        # The inputs read per evaluation, one after the other, and where each task row's
        # command and activation sit among their values.
        self._input_list = []
        command_index, activation_index = [], []
        offset = 0
        for task in tasks:
            self._input_list += [self._command_ports[task.name],
                                 self._activation_ports[task.name]]
            command_index += range(offset, offset + task.num_ydot)
            activation_index += [offset + task.num_ydot] * task.num_ydot
            offset += task.num_ydot + 1
        self._command_index = np.array(command_index, dtype=np.int64)
        self._activation_index = np.array(activation_index, dtype=np.int64)

    # ----------------------------------------------------------------------------------------
    # Accessors.

    @property
    def tasks(self) -> tuple[TaskCoordinate, ...]:
        return tuple(self._tasks)

    @property
    def config(self) -> TaskSpaceControllerConfig:
        return self._config

    @property
    def controlled_velocity_indices(self) -> np.ndarray:
        """Indices in v of the controlled joints (arm joints first, then hand joints)."""
        return self._v_R.copy()

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_task_command_input_port(self, task_name: str) -> InputPort:
        return self._port(self._command_ports, task_name)

    def get_activation_input_port(self, task_name: str) -> InputPort:
        return self._port(self._activation_ports, task_name)

    def get_acceleration_output_port(self) -> OutputPort:
        """vdot_R (arm joints, then hand joints): the accelerations that the torques
        command, before the inverse dynamics and the effort limits. A kinematic model of the
        robot integrates them (the predictor's)."""
        return self._acceleration

    def get_actuation_output_port(self) -> OutputPort:
        return self._actuation

    def get_generalized_force_output_port(self) -> OutputPort:
        return self._generalized_force

    def get_saturation_output_port(self) -> OutputPort:
        return self._saturation

    def _port(self, ports: dict[str, InputPort], task_name: str) -> InputPort:
        if task_name not in ports:
            raise ValueError(
                f"TaskSpaceInverseDynamics: unknown task {task_name!r}; the tasks are {list(ports)}"
            )
        return ports[task_name]

    # ----------------------------------------------------------------------------------------
    # Computation.

    def _fail_input(self, context: Context, port: InputPort, what: str, value) -> None:
        raise ValueError(
            f"TaskSpaceInverseDynamics '{self.get_name()}' at t = {context.get_time():.6g} s: "
            f"input '{port.get_name()}' {what}, got {np.asarray(value).tolist()}"
        )

    def _read_plant_state(self, context: Context) -> np.ndarray:
        x = self._plant_state.Eval(context)
        if not np.isfinite(x).all():
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the plant_state "
                f"input is not finite"
            )
        return x

    def _values(self, context: Context) -> np.ndarray:
        """Every task input's value, one after the other (see ``_command_index``)."""
        if not self._input_list:
            return np.zeros(0)
        return np.concatenate([port.Eval(context) for port in self._input_list])

    def _report_inputs(self, context: Context, status: int) -> None:
        """Raises the error that a kernel status (a command or activation not finite, an
        activation outside [0, 1]) stands for, naming the input."""
        for task in self._tasks:
            command_port = self._command_ports[task.name]
            activation_port = self._activation_ports[task.name]
            ydot_des = command_port.Eval(context)
            if not np.isfinite(ydot_des).all():
                self._fail_input(context, command_port, "must be finite", ydot_des)
            a = activation_port.Eval(context)
            if not np.isfinite(a).all():
                self._fail_input(context, activation_port, "must be finite", a)
            if not 0.0 <= a[0] <= 1.0:
                self._fail_input(context, activation_port, "must be in [0, 1]", a)

    def _jacobians_and_biases(self, context, x: np.ndarray):
        """(J, Jdot v) of the used coordinates' rows at the plant state x."""
        if self._evaluator is None:
            return np.zeros((0, self._nv)), np.zeros(0)
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        _, J, bias = self._evaluator.Evaluate(self._plant_context)
        return J, bias

    def _biases_at(self, x_f: np.ndarray) -> np.ndarray:
        """Jdot v of the used coordinates' rows at the (followed) state x_f."""
        return self._jacobians_and_biases(None, x_f)[1].copy()

    def CalcDesiredAcceleration(self, context: Context) -> np.ndarray:
        """vdot_R = J# (a_y - Jdot v) - N xi for the controlled velocities (arm, hand)."""
        return self._accelerate(context, self._read_plant_state(context))

    def _accelerate(self, context, x: np.ndarray) -> np.ndarray:
        """vdot_R from the plant state and the task inputs (one kernel call; two where a
        free body's velocity is scaled to the followed speeds, with the biases at it)."""
        cfg = self._config
        nq = self._nq
        values = self._values(context)
        J, bias = self._jacobians_and_biases(context, x)
        v = x[nq:]
        v_followed = np.empty(self._nv)
        vdot = np.empty(self._n_R)
        args = (self._free_v, self._followed_w2, self._followed_u2, values,
                self._command_index, self._activation_index, self._merged_row,
                self._row_gain, cfg.regularization, cfg.null_space_regularization,
                self._blending, cfg.joint_damping, cfg.joint_limit_gain,
                cfg.joint_limit_margin, cfg.posture_gain, self._q_posture, x[self._q_R],
                x[nq + self._v_R], self._q_lower,
                self._q_upper, self._n_arm, cfg.joint_velocity_gain,
                cfg.joint_velocity_limit_scale, self._v_lower, self._v_upper, v_followed, vdot)
        status = kernels.controller_acceleration(J, bias, self._G, v, True, *args)
        if status == kernels.FOLLOWED:
            x_f = np.concatenate([x[:nq], v_followed])
            status = kernels.controller_acceleration(J, self._biases_at(x_f), self._G,
                                                     v_followed, False, *args)
        if status != kernels.DONE:
            self._report_inputs(context, status)
        return vdot

    def CalcTorques(self, context: Context) -> tuple[np.ndarray, np.ndarray]:
        """Returns (u_saturated, u_commanded), both in the order of the plant's actuation."""
        x = self._read_plant_state(context)
        vdot_R = self._accelerate(context, x)
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        return self._torques(context, vdot_R)

    def _torques(self, context: Context, vdot_R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u_saturated, u_commanded) for the controlled accelerations vdot_R, on the scratch
        context that holds the plant state."""
        plant, pc = self._plant, self._plant_context
        vdot = np.zeros(self._nv)
        arm = self._v_R[: self._n_arm]
        vdot[arm] = vdot_R[: self._n_arm]
        plant.CalcForceElementsContribution(pc, self._forces)
        tau = plant.CalcInverseDynamics(pc, vdot, self._forces)
        T_R = self._G.T @ tau
        T_R[self._n_arm :] += self._I_h * vdot_R[self._n_arm :]
        if not np.all(np.isfinite(T_R)):
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the torque is "
                f"not finite"
            )
        u = np.zeros(self._nu)
        u[self._u_R] = T_R
        u_sat = u.copy()
        u_sat[self._u_R] = np.minimum(np.maximum(T_R, -self._effort_limit), self._effort_limit)
        return u_sat, u


class MergedTaskSpaceInverseDynamics(TaskSpaceInverseDynamics):
    """:class:`TaskSpaceInverseDynamics` on a :class:`TaskKinematics`, with one command input
    per movement primitive and the rows of tasks that share a coordinate merged.

    .. pydrake_system::

        name: MergedTaskSpaceInverseDynamics
        input_ports:
        - plant_state
        - task_jacobians
        - <primitive>.command (one per primitive)
        output_ports:
        - actuation
        - generalized_force
        - saturation
        - acceleration

    Ports: ``plant_state`` as for the base; ``task_jacobians`` is the ``jacobians`` output of
    the :class:`~drake_hds.primitives.task_coordinates.TaskKinematics` that evaluates every
    task's coordinate (the system evaluates no Jacobian itself, but where a followed speed
    scales the object's velocity: then the biases at that velocity,
    :meth:`~drake_hds.primitives.task_coordinates.TaskKinematics.CalcBiases`);
    ``<primitive>.command`` is a movement primitive's ``command`` output, [ydot_des of each of
    its parts (its tasks, in order); a].

    **Merged rows.** Tasks on one coordinate (the same rows J of the kinematics: Pre-Grasp and
    Grasp on the hand position in the book frame) enter the weighted least squares of J#
    once, with the summed weight W = sum_k w_k and the weighted mean target
    T = sum_k w_k t_k / W (t_k = a_y,k - Jdot v, w_k from :func:`blending_weights` of its
    activation; the same for the null space's weights). Since
    sum_k w_k |J x - t_k|^2 = W |J x - T|^2 + const, J# and N are those of one row block per
    task: the torques agree to rounding (tested), at the cost of one row block per coordinate.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        kinematics,
        arm_joints: Sequence[Joint],
        hand_joints: Sequence[Joint] = (),
        couplings: Sequence[tuple[Joint, Joint, float]] = (),
        primitives: Sequence[tuple[str, Sequence[TaskCoordinate]]],
        config: TaskSpaceControllerConfig | None = None,
        posture: Sequence[float] | None = None,
    ):
        """As :class:`TaskSpaceInverseDynamics`, with ``kinematics`` the TaskKinematics that
        evaluates the tasks (each must be one of its coordinates, by name) and ``primitives``
        the (name, its parts' task coordinates) of each movement primitive whose ``command``
        drives them.

        Raises:
            ValueError: naming the argument that is not as expected.
        """
        self._kinematics = kinematics
        self._primitives = [(name, list(parts)) for name, parts in primitives]
        super().__init__(
            plant, arm_joints=arm_joints, hand_joints=hand_joints, couplings=couplings,
            tasks=[t for _, parts in self._primitives for t in parts], config=config,
            posture=posture,
        )

    def _declare_task_inputs(self, tasks: list[TaskCoordinate]) -> None:
        kinematics = self._kinematics
        groups, rows = [], []
        for task in tasks:
            try:
                k = kinematics.coordinate_index(task.name)
            except ValueError as e:
                raise ValueError(f"MergedTaskSpaceInverseDynamics.tasks: {e}") from None
            if kinematics.coordinates[k].num_ydot != task.num_ydot:
                raise ValueError(
                    f"MergedTaskSpaceInverseDynamics.tasks: task {task.name!r} has "
                    f"{task.num_ydot} rows, its coordinate in the kinematics has "
                    f"{kinematics.coordinates[k].num_ydot}"
                )
            groups.append(k)
            rows.append(np.arange(kinematics.rows(k).start, kinematics.rows(k).stop))
        # The kinematics' rows that some task uses, in kinematics order, and per task row
        # its index among them.
        used = sorted(set(groups))
        self._used_rows = (
            np.concatenate([np.arange(kinematics.rows(k).start, kinematics.rows(k).stop)
                            for k in used]) if used else np.zeros(0, dtype=int)
        )
        position = {int(r): i for i, r in enumerate(self._used_rows)}
        task_rows = np.concatenate(rows) if rows else np.zeros(0, dtype=int)
        self._merged_row = np.array([position[int(r)] for r in task_rows], dtype=np.int64)
        self._row_sizes = np.array([t.num_ydot for t in tasks], dtype=int)
        self._jacobians = self.DeclareAbstractInputPort(
            "task_jacobians", kinematics.get_jacobians_output_port().Allocate()
        )
        # Per primitive: its command input and the task rows it fills; where each task row's
        # command and activation sit in the inputs' values one after the other.
        self._command_inputs = []
        command_index, activation_index = [], []
        row = offset = 0
        for name, parts in self._primitives:
            size = sum(t.num_ydot for t in parts)
            port = self.DeclareVectorInputPort(f"{name}.command", size + 1)
            self._command_inputs.append((port, slice(row, row + size)))
            command_index += range(offset, offset + size)
            activation_index += [offset + size] * size
            row += size
            offset += size + 1
        self._input_list = [port for port, _ in self._command_inputs]
        self._command_index = np.array(command_index, dtype=np.int64)
        self._activation_index = np.array(activation_index, dtype=np.int64)
        self._num_task_rows = row

    def get_task_jacobians_input_port(self) -> InputPort:
        return self._jacobians

    def get_command_input_port(self, primitive: str) -> InputPort:
        """The ``command`` input of the primitive named ``primitive``."""
        return self.GetInputPort(f"{primitive}.command")

    def get_task_command_input_port(self, task_name: str) -> InputPort:
        raise ValueError(
            "MergedTaskSpaceInverseDynamics: the commands come on each primitive's "
            "'<primitive>.command' input"
        )

    def get_activation_input_port(self, task_name: str) -> InputPort:
        raise ValueError(
            "MergedTaskSpaceInverseDynamics: the activations come on each primitive's "
            "'<primitive>.command' input"
        )

    def _report_inputs(self, context: Context, status: int) -> None:
        values = {name: port.Eval(context) for (name, _), port in zip(
            self._primitives, self._input_list, strict=True)}
        bad = [name for name, value in values.items() if not np.isfinite(value).all()]
        if bad:
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the command of "
                f"primitive(s) {bad} is not finite (the primitive or its activation dynamics "
                f"diverged)"
            )
        for name, value in values.items():
            if not 0.0 <= value[-1] <= 1.0:
                self._fail_input(context, self.get_command_input_port(name),
                                 "has an activation outside [0, 1]", [value[-1]])

    def _jacobians_and_biases(self, context, x: np.ndarray):
        J_all, bias_all = self._jacobians.Eval(context)
        return J_all[self._used_rows], bias_all[self._used_rows]

    def _biases_at(self, x_f: np.ndarray) -> np.ndarray:
        return self._kinematics.CalcBiases(x_f)[self._used_rows]


def AddTaskSpaceController(
    builder: DiagramBuilder,
    *,
    plant: MultibodyPlant,
    arm_joints: Sequence[Joint],
    hand_joints: Sequence[Joint] = (),
    couplings: Sequence[tuple[Joint, Joint, float]] = (),
    tasks: Sequence[TaskCoordinate],
    config: TaskSpaceControllerConfig | None = None,
    task_commands: Mapping[str, tuple[OutputPort, OutputPort]] | None = None,
    name: str = "task_space_controller",
) -> TaskSpaceInverseDynamics:
    """Adds a :class:`TaskSpaceInverseDynamics` and wires it to the plant.

    Connects the plant's ``state`` output to ``plant_state`` and ``actuation`` to the plant's
    ``actuation`` input. ``task_commands`` maps a task name to the (command, activation)
    output ports that drive it, for instance an MP's (``task_command``, ``command_weight``);
    tasks not listed are left for the caller to connect.

    Raises:
        ValueError: for an unknown task name or a port of the wrong size.
    """
    controller = builder.AddSystem(
        TaskSpaceInverseDynamics(
            plant,
            arm_joints=arm_joints,
            hand_joints=hand_joints,
            couplings=couplings,
            tasks=tasks,
            config=config,
        )
    )
    controller.set_name(name)
    builder.Connect(plant.get_state_output_port(), controller.get_plant_state_input_port())
    builder.Connect(controller.get_actuation_output_port(), plant.get_actuation_input_port())
    for task_name, (command, activation) in (task_commands or {}).items():
        for kind, source, sink in (
            ("command", command, controller.get_task_command_input_port(task_name)),
            ("activation", activation, controller.get_activation_input_port(task_name)),
        ):
            if source.size() != sink.size():
                raise ValueError(
                    f"AddTaskSpaceController.task_commands[{task_name!r}]: the {kind} port "
                    f"'{source.get_name()}' has size {source.size()}, expected {sink.size()}"
                )
            builder.Connect(source, sink)
    return controller
