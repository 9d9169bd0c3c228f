"""Joint-space PD control with gravity compensation for the WAM + BarrettHand scenes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiagramBuilder, LeafSystem

from drake_hds.errors import SimulationDivergedError
from drake_hds.robot._scene import RobotScene, hand_coupling_matrix


def _default_kp() -> list[float]:
    return [400.0, 400.0, 150.0, 120.0, 20.0, 20.0, 4.0, 0.5, 3.0, 3.0, 3.0]


def _default_kd() -> list[float]:
    return [40.0, 40.0, 12.0, 10.0, 1.0, 1.0, 0.2, 0.02, 0.08, 0.08, 0.08]


@dataclass
class JointPdGains:
    """Gains of :class:`JointPdController`, one per actuator (7 arm, then spread, F1, F2, F3).

    Attributes:
        kp: (11,) position gains, N m / rad.
        kd: (11,) velocity gains, N m s / rad.
    """

    kp: list[float] = field(default_factory=_default_kp)
    kd: list[float] = field(default_factory=_default_kd)


class JointPdController(LeafSystem):
    """Joint-space PD with gravity compensation on the 11 actuated joints of a robot scene.

        u = clip( Kp (q_d - q_a) - Kd v_a - N^T tau_g(q),  -u_max, u_max )

    where q_a, v_a are the actuated joints' positions and velocities (actuator order), q_d the
    desired positions, tau_g(q) the plant's gravity generalized forces on the 15 robot joints
    (the book and other free bodies are not compensated: their weight reaches the robot through
    contact only), N the coupling matrix of :func:`hand_coupling_matrix` (so the actuators of
    the coupled hand joints also carry the weight of the distal links and of F2's spread), and
    u_max the actuators' effort limits.

    .. pydrake_system::

        name: JointPdController
        input_ports:
        - estimated_state
        - desired_position
        output_ports:
        - actuation
    """

    def __init__(self, *, scene: RobotScene, gains: JointPdGains | None = None):
        """Builds the controller for ``scene``.

        Args:
            scene: the robot scene; its plant is used for gravity compensation (an internal
                context, never the live one).
            gains: PD gains; default :class:`JointPdGains`.

        Raises:
            ValueError: a gain vector does not have 11 finite, non-negative entries.
        """
        super().__init__()
        gains = JointPdGains() if gains is None else gains
        kp = np.asarray(gains.kp, dtype=float)
        kd = np.asarray(gains.kd, dtype=float)
        n_u = len(scene.actuated_joints)
        for name, k in (("kp", kp), ("kd", kd)):
            if k.shape != (n_u,) or not np.all(np.isfinite(k)) or np.any(k < 0):
                raise ValueError(
                    f"gains.{name}: expected {n_u} finite non-negative gains, got {k.tolist()}"
                )
        self._scene = scene
        self._plant = scene.plant
        self._plant_context = scene.plant.CreateDefaultContext()
        self._kp = kp
        self._kd = kd
        self._nq = scene.plant.num_positions()
        self._q_index = np.array(scene.actuated_position_indices)
        self._v_index = np.array(scene.actuated_velocity_indices) + self._nq
        self._robot_v = np.array(scene.robot_velocity_indices)
        self._N_T = hand_coupling_matrix(scene).T
        self._u_max = np.array(
            [
                self._plant.get_joint_actuator(a).effort_limit()
                for a in self._plant.GetJointActuatorIndices()
            ]
        )
        self._estimated_state = self.DeclareVectorInputPort(
            name="estimated_state", size=self._nq + scene.plant.num_velocities()
        )
        self._desired_position = self.DeclareVectorInputPort(name="desired_position", size=n_u)
        self._actuation = self.DeclareVectorOutputPort(
            name="actuation", size=n_u, calc=self._calc_actuation
        )
        self.set_name("joint_pd_controller")

    def get_estimated_state_input_port(self):
        """The plant state x = [q; v] (``plant.get_state_output_port()``)."""
        return self._estimated_state

    def get_desired_position_input_port(self):
        """The (11,) desired actuated joint positions, rad, actuator order."""
        return self._desired_position

    def get_actuation_output_port(self):
        """The (11,) actuator torques, N m, for ``plant.get_actuation_input_port()``."""
        return self._actuation

    def _calc_actuation(self, context: Context, output: BasicVector) -> None:
        x = self._estimated_state.Eval(context)
        q_d = self._desired_position.Eval(context)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(q_d))):
            raise SimulationDivergedError(
                f"t = {context.get_time():.4f} s: {self.get_name()}: non-finite state or "
                "desired position"
            )
        self._plant.SetPositions(self._plant_context, x[: self._nq])
        tau_g = self._plant.CalcGravityGeneralizedForces(self._plant_context)
        u = (
            self._kp * (q_d - x[self._q_index])
            - self._kd * x[self._v_index]
            - self._N_T @ tau_g[self._robot_v]
        )
        output.SetFromVector(np.clip(u, -self._u_max, self._u_max))


def add_joint_pd_controller(
    builder: DiagramBuilder,
    *,
    scene: RobotScene,
    gains: JointPdGains | None = None,
) -> JointPdController:
    """Adds a :class:`JointPdController` wired to the plant's state and actuation ports.

    The controller's ``desired_position`` input is left for the caller to connect.
    """
    controller = builder.AddSystem(JointPdController(scene=scene, gains=gains))
    builder.Connect(
        scene.plant.get_state_output_port(), controller.get_estimated_state_input_port()
    )
    builder.Connect(controller.get_actuation_output_port(), scene.plant.get_actuation_input_port())
    return controller
