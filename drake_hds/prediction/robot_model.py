"""The robot models of the look-ahead: what the hierarchy's commands do to the robot's state."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from drake_hds.errors import SimulationDivergedError
from drake_hds.instrument import callback


class KinematicRobot(LeafSystem):
    """The robot as a double integrator of the controller's commanded accelerations.

    .. pydrake_system::

        name: KinematicRobot
        input_ports:
        - acceleration
        output_ports:
        - plant_state
        - generalized_acceleration

    The state is [q_R; v_R] of the controlled joints R (``arm_joints`` then
    ``hand_joints``, the order of the controller's ``acceleration`` output):

        d/dt q_R = sat_v(v_R),    d/dt v_R = sat_a(vdot_R)  (vdot_R: the ``acceleration``
                                                              input)

    continuous with ``time_step`` 0; with ``time_step`` h > 0 discrete, advanced by a
    semi-implicit Euler step at every multiple of h (v first, then q with the new v), as
    the SAP plant steps: y moves by h J v_next over a step, the rate that the
    ``generalized_acceleration`` output gives the hierarchy's task kinematics
    (``next_task_states``) for the primitives' predictions. The controller's velocity loop
    a = k (ydot_des - ydot) then moves ydot by h k of the gap per step; the look-ahead gives
    it the gain (1 - exp(-k h)) / h, which makes that step the exact one of the loop (see
    prediction_controller_config).

    This is what the robot would do if the controller's inverse dynamics (paper Eq. 2) were
    exact and nothing touched it: the torques T = M vdot_R + h + g realise vdot_R on the
    real arm up to model error, effort limits and contact.

    The saturations are the robot's own limits: sat_a clips each joint's acceleration to
    ``acceleration_limits`` (what its effort limit gives its own inertia, see
    :func:`acceleration_limits`), sat_v its velocity to ``velocity_limits`` (default none:
    the simulated WAM, like Drake's plant, does not enforce its published velocity limits,
    and its reach exceeds them, J7 at 3.6 against 1.05 rad/s) and stops a joint at its
    position limits (the mechanical stop: no velocity beyond a limit, and the output's q
    clamped to it). Besides keeping the model physical, they keep it bounded under an
    explicit step that cannot resolve the controller's stiffest terms: the joint-limit
    barrier's stiffness grows without bound towards a limit, and a 10 ms Euler step of it
    would otherwise diverge.

    ``generalized_acceleration`` (nv) is the acceleration of every plant velocity over the
    coming step: the saturated vdot_R, the coupled joints' ratio times their leader's, and 0
    for the rest; it depends on the state and the input.

    ``plant_state`` (nq + nv) is a full state vector of the plant, the input the hierarchy's
    task coordinates read: the held vector (:meth:`SetFromPlantState`, a numeric parameter)
    with the controlled joints' entries replaced by the state, and each joint that the plant
    couples to a controlled one (``couplings``: follower, leader, ratio) moved by ratio times
    its leader's displacement from the held vector. Every other entry (the object's free
    body) stays as held, with zero velocity: the look-ahead assumes the perceived
    environment to stand still. The output depends on the state and the parameter only.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        arm_joints: Sequence[Joint],
        hand_joints: Sequence[Joint] = (),
        couplings: Sequence[tuple[Joint, Joint, float]] = (),
        velocity_limits: Sequence[float] | None = None,
        acceleration_limits: Sequence[float] | None = None,
        time_step: float = 0.0,
    ):
        """
        Args:
            velocity_limits: per controlled joint [rad/s]; default inf.
            acceleration_limits: per controlled joint [rad/s^2]; default inf.
            time_step: 0 (continuous state) or the step of the discrete state [s].
        """
        super().__init__()
        self.set_name("kinematic_robot")
        joints = [*arm_joints, *hand_joints]
        for joint in joints:
            if joint.num_positions() != 1 or joint.num_velocities() != 1:
                raise ValueError(
                    f"KinematicRobot: expected single-DoF joints, got '{joint.name()}'"
                )
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._q_R = np.array([j.position_start() for j in joints], dtype=int)
        self._v_R = np.array([j.velocity_start() for j in joints], dtype=int)
        n = len(joints)
        self._n = n
        self._lower = np.array([j.position_lower_limits()[0] for j in joints])
        self._upper = np.array([j.position_upper_limits()[0] for j in joints])
        v_max = (np.full(n, np.inf) if velocity_limits is None
                 else np.asarray(velocity_limits, dtype=float))
        a_max = (np.full(n, np.inf) if acceleration_limits is None
                 else np.asarray(acceleration_limits, dtype=float))
        for name, value in (("velocity_limits", v_max), ("acceleration_limits", a_max)):
            if value.shape != (n,) or not np.all(value > 0):
                raise ValueError(
                    f"KinematicRobot.{name}: expected {n} numbers > 0, got {value.tolist()}"
                )
        self._v_max, self._a_max = v_max, a_max
        leader_of = {int(j.index()): k for k, j in enumerate(joints)}
        self._followers = []
        for follower, leader, ratio in couplings:
            if int(leader.index()) not in leader_of:
                raise ValueError(
                    f"KinematicRobot.couplings: leader joint '{leader.name()}' is not a "
                    f"controlled joint"
                )
            self._followers.append(
                (follower.position_start(), follower.velocity_start(),
                 leader_of[int(leader.index())], float(ratio))
            )
        if not (np.isfinite(time_step) and time_step >= 0):
            raise ValueError(f"KinematicRobot.time_step: expected a step >= 0 s, got "
                             f"{time_step!r}")
        self._time_step = float(time_step)
        if self._time_step > 0:
            self._state_index = self.DeclareDiscreteState(2 * n)
            self.DeclarePeriodicDiscreteUpdateEvent(
                self._time_step, 0.0, callback(self, "update", self._update))
            state = self.xd_ticket()
        else:
            self._state_index = None
            self.DeclareContinuousState(2 * n)
            state = self.xc_ticket()
        self._held = self.DeclareNumericParameter(BasicVector(np.zeros(self._nq + self._nv)))
        self._acceleration = self.DeclareVectorInputPort("acceleration", n)
        self._plant_state = self.DeclareVectorOutputPort(
            "plant_state", self._nq + self._nv,
            callback(self, "plant_state", self._calc_plant_state),
            prerequisites_of_calc={state, self.all_parameters_ticket()},
        )
        self._generalized_acceleration = self.DeclareVectorOutputPort(
            "generalized_acceleration", self._nv,
            callback(self, "generalized_acceleration", self._calc_generalized_acceleration),
            prerequisites_of_calc={state, self._acceleration.ticket()},
        )

    @property
    def num_controlled_joints(self) -> int:
        return self._n

    def get_acceleration_input_port(self):
        return self._acceleration

    def get_plant_state_output_port(self):
        return self._plant_state

    def get_generalized_acceleration_output_port(self):
        return self._generalized_acceleration

    def SetFromPlantState(self, context: Context, x_plant: np.ndarray) -> None:
        """Holds the plant state ``x_plant`` ([q; v]) in ``context`` (this system's own):
        the controlled joints start from its q and v, everything else stays at its q, at
        rest."""
        x_plant = np.asarray(x_plant, dtype=float)
        if x_plant.shape != (self._nq + self._nv,):
            raise ValueError(
                f"KinematicRobot.SetFromPlantState: expected {self._nq + self._nv} numbers, "
                f"got shape {x_plant.shape}"
            )
        held = x_plant.copy()
        held[self._nq :] = 0.0
        context.get_mutable_numeric_parameter(self._held).SetFromVector(held)
        x = np.concatenate([x_plant[self._q_R], x_plant[self._nq + self._v_R]])
        if self._state_index is None:
            context.SetContinuousState(x)
        else:
            context.SetDiscreteState(self._state_index, x)

    def _state(self, context: Context) -> np.ndarray:
        if self._state_index is None:
            return context.get_continuous_state_vector().CopyToVector()
        return context.get_discrete_state(self._state_index).get_value()

    def _rates(self, context: Context, q: np.ndarray, v: np.ndarray):
        """(qdot, vdot) at the state (q, v), with the saturations and stops."""
        vdot = self._acceleration.Eval(context)
        if not np.all(np.isfinite(vdot)):
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the commanded "
                f"acceleration is not finite"
            )
        vdot = np.clip(vdot, -self._a_max, self._a_max)
        # No acceleration beyond the velocity limits, no motion beyond the position limits.
        vdot[((v >= self._v_max) & (vdot > 0)) | ((v <= -self._v_max) & (vdot < 0))] = 0.0
        qdot = np.clip(v, -self._v_max, self._v_max)
        stop = ((q >= self._upper) & (qdot > 0)) | ((q <= self._lower) & (qdot < 0))
        qdot[stop] = 0.0
        vdot[stop & (v * vdot > 0)] = 0.0
        return qdot, vdot

    def _position_rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """qdot = sat_v(v), zero into a position limit."""
        qdot = np.clip(v, -self._v_max, self._v_max)
        qdot[((q >= self._upper) & (qdot > 0)) | ((q <= self._lower) & (qdot < 0))] = 0.0
        return qdot

    def _calc_generalized_acceleration(self, context: Context, output: BasicVector) -> None:
        x = self._state(context)
        n = self._n
        _, vdot = self._rates(context, x[:n], x[n:])
        out = np.zeros(self._nv)
        out[self._v_R] = vdot
        for _, iv, k, ratio in self._followers:
            out[iv] = ratio * vdot[k]
        output.SetFromVector(out)

    def DoCalcTimeDerivatives(self, context: Context, derivatives) -> None:
        if self._state_index is not None:
            return  # discrete state: a Diagram asks every subsystem
        x = self._state(context)
        qdot, vdot = self._rates(context, x[: self._n], x[self._n :])
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([qdot, vdot]))

    def _update(self, context: Context, discrete_state) -> None:
        x = self._state(context)
        n, h = self._n, self._time_step
        q, v = x[:n], x[n:]
        _, vdot = self._rates(context, q, v)
        v_next = v + h * vdot
        q_next = q + h * self._position_rate(q, v_next)
        # The mechanical stops: no position beyond a limit, no velocity into it.
        v_next[((q_next >= self._upper) & (v_next > 0))
               | ((q_next <= self._lower) & (v_next < 0))] = 0.0
        discrete_state.set_value(
            self._state_index,
            np.concatenate([np.clip(q_next, self._lower, self._upper), v_next]))

    def _calc_plant_state(self, context: Context, output: BasicVector) -> None:
        held = context.get_numeric_parameter(self._held).get_value()
        x = self._state(context)
        n, nq = self._n, self._nq
        q = np.clip(x[:n], self._lower, self._upper)
        v = np.clip(x[n:], -self._v_max, self._v_max)
        out = held.copy()
        out[self._q_R] = q
        out[nq + self._v_R] = v
        for iq, iv, k, ratio in self._followers:
            out[iq] = held[iq] + ratio * (q[k] - held[self._q_R[k]])
            out[nq + iv] = ratio * v[k]
        output.SetFromVector(out)


def acceleration_limits(
    plant: MultibodyPlant, plant_context: Context, joints: Sequence[Joint],
    inertias: Sequence[float | None] | None = None,
) -> np.ndarray:
    """Per joint, |tau_max| / M_jj: the acceleration its actuator's effort limit gives the
    joint's own inertia (M's diagonal at the configuration in ``plant_context``, or the given
    ``inertias`` where not None: the controller's virtual inertia of the hand's joints). A
    joint without an actuator or effort limit gets inf."""
    M = plant.CalcMassMatrix(plant_context)
    effort = {}
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        effort[int(actuator.joint().index())] = actuator.effort_limit()
    limits = []
    inertias = list(inertias) if inertias is not None else [None] * len(joints)
    for joint, inertia in zip(joints, inertias, strict=True):
        tau = effort.get(int(joint.index()), np.inf)
        m = M[joint.velocity_start(), joint.velocity_start()] if inertia is None else inertia
        limits.append(tau / m if np.isfinite(tau) and tau > 0 else np.inf)
    return np.array(limits)


__all__ = ["KinematicRobot", "acceleration_limits"]
