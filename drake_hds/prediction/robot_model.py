"""The robot models of the look-ahead: what the hierarchy's commands do to the robot's state."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from drake_hds.errors import SimulationDivergedError


class KinematicRobot(LeafSystem):
    """The robot as a double integrator of the controller's commanded accelerations.

    .. pydrake_system::

        name: KinematicRobot
        input_ports:
        - acceleration
        output_ports:
        - plant_state

    The continuous state is [q_R; v_R] of the controlled joints R (``arm_joints`` then
    ``hand_joints``, the order of the controller's ``acceleration`` output):

        d/dt q_R = sat_v(v_R),    d/dt v_R = sat_a(vdot_R)  (vdot_R: the ``acceleration``
                                                              input)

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
    ):
        """
        Args:
            velocity_limits: per controlled joint [rad/s]; default inf.
            acceleration_limits: per controlled joint [rad/s^2]; default inf.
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
        self.DeclareContinuousState(2 * n)
        self._held = self.DeclareNumericParameter(BasicVector(np.zeros(self._nq + self._nv)))
        self._acceleration = self.DeclareVectorInputPort("acceleration", n)
        self._plant_state = self.DeclareVectorOutputPort(
            "plant_state", self._nq + self._nv, self._calc_plant_state,
            prerequisites_of_calc={self.xc_ticket(), self.all_parameters_ticket()},
        )

    @property
    def num_controlled_joints(self) -> int:
        return self._n

    def get_acceleration_input_port(self):
        return self._acceleration

    def get_plant_state_output_port(self):
        return self._plant_state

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
        context.SetContinuousState(
            np.concatenate([x_plant[self._q_R], x_plant[self._nq + self._v_R]])
        )

    def DoCalcTimeDerivatives(self, context: Context, derivatives) -> None:
        x = context.get_continuous_state_vector().CopyToVector()
        vdot = self._acceleration.Eval(context)
        if not np.all(np.isfinite(vdot)):
            raise SimulationDivergedError(
                f"t = {context.get_time():.6g} s, system '{self.get_name()}': the commanded "
                f"acceleration is not finite"
            )
        q, v = x[: self._n], x[self._n :]
        vdot = np.clip(vdot, -self._a_max, self._a_max)
        # No acceleration beyond the velocity limits, no motion beyond the position limits.
        vdot[((v >= self._v_max) & (vdot > 0)) | ((v <= -self._v_max) & (vdot < 0))] = 0.0
        qdot = np.clip(v, -self._v_max, self._v_max)
        stop = ((q >= self._upper) & (qdot > 0)) | ((q <= self._lower) & (qdot < 0))
        qdot[stop] = 0.0
        vdot[stop & (v * vdot > 0)] = 0.0
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([qdot, vdot]))

    def _calc_plant_state(self, context: Context, output: BasicVector) -> None:
        held = context.get_numeric_parameter(self._held).get_value()
        x = context.get_continuous_state_vector().CopyToVector()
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
