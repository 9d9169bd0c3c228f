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

        d/dt q_R = v_R,    d/dt v_R = vdot_R (the ``acceleration`` input).

    This is what the robot would do if the controller's inverse dynamics (paper Eq. 2) were
    exact and nothing touched it: the torques T = M vdot_R + h + g realise vdot_R on the
    real arm up to model error, effort limits and contact.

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
    ):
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
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([x[self._n :], vdot]))

    def _calc_plant_state(self, context: Context, output: BasicVector) -> None:
        held = context.get_numeric_parameter(self._held).get_value()
        x = context.get_continuous_state_vector().CopyToVector()
        n, nq = self._n, self._nq
        out = held.copy()
        out[self._q_R] = x[:n]
        out[nq + self._v_R] = x[n:]
        for iq, iv, k, ratio in self._followers:
            out[iq] = held[iq] + ratio * (x[k] - held[self._q_R[k]])
            out[nq + iv] = ratio * x[n + k]
        output.SetFromVector(out)


__all__ = ["KinematicRobot"]
