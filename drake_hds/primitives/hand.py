"""Hand primitives: Fingers Open, Fingers Close (with the grasping force), and a force sensor."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import Body
from pydrake.systems.framework import LeafSystem, OutputPort

from drake_hds.primitives import scalar_math as sm
from drake_hds.primitives.attractor import LinearAttractorPrimitive
from drake_hds.primitives.config import FingersConfig


class FingersOpenPrimitive(LinearAttractorPrimitive):
    """Fingers Open: a saturated linear attractor on the finger joint angles.

    y = finger joint angles [rad], y* = the open posture (``FingersConfig.goal``),
    g = min(1, |y* - y| / goal_range). Ports and prediction as for every
    :class:`~drake_hds.primitives.movement_primitive.MovementPrimitive`.

    .. pydrake_system::

        name: FingersOpenPrimitive
        input_ports:
        - activation
        - task_state
        output_ports:
        - task_command
        - command_weight
        - goal_distance
        - responsibility
        - prediction_error
        - y_hat
        - state
    """

    def __init__(self, config: FingersConfig):
        config.validate()
        super().__init__(config.as_attractor())


class FingersClosePrimitive(LinearAttractorPrimitive):
    """Fingers Close: closes the fingers until the measured grasping force is reached.

    The command is the saturated attractor towards y* (a posture closed beyond the object).
    The goal distance includes the grasping force F (input ``grasp_force``, e.g. from
    :class:`GraspForceSensor`), and the prediction error includes a drop of F below what the
    MP expects (the object slips out of the hand); see :class:`FingersConfig`::

        g_q = min(1, |y* - y| / goal_range),  g_F = max(0, 1 - F / grasp_force)
        g   = g_F (1 - position_weight (1 - g_q))
        dF_hat/dt = (F - F_hat) / force_time_constant
        p   = min(1, max(|y - y_hat| / error_scale, (F_hat - F) / (force_error_fraction F_g)))

    .. pydrake_system::

        name: FingersClosePrimitive
        input_ports:
        - activation
        - task_state
        - grasp_force
        output_ports:
        - task_command
        - command_weight
        - goal_distance
        - responsibility
        - prediction_error
        - y_hat
        - state

    Continuous state: [y_hat (n); F_hat (1)]. F_hat starts at the measured F.
    """

    def __init__(self, config: FingersConfig):
        config.validate()
        self._inv_grasp_force = 1.0 / float(config.grasp_force)
        self._position_weight = float(config.position_weight)
        self._inv_force_time_constant = 1.0 / float(config.force_time_constant)
        self._inv_force_error = 1.0 / (config.force_error_fraction * config.grasp_force)
        super().__init__(
            config.as_attractor(),
            ds_initial_state=[0.0],
            extra_inputs=[("grasp_force", 1)],
            prediction_uses_extra_inputs=True,
        )
        self._grasp_force = self.get_extra_input_port("grasp_force")

    def get_grasp_force_input_port(self):
        return self._grasp_force

    def _raw_goal_distance(self, goal, y, x, extra):
        g_q = sm.minimum(1.0, super()._raw_goal_distance(goal, y, x, extra))
        F = extra["grasp_force"][0]
        g_F = sm.maximum(0.0, 1.0 - F * self._inv_grasp_force)
        return g_F * (1.0 - self._position_weight * (1.0 - g_q))

    def _extra_prediction_error(self, x, extra):
        return (x[self._n] - extra["grasp_force"][0]) * self._inv_force_error

    def _ds_derivatives(self, goal, y, ydot, x, a, extra) -> list:
        return [(extra["grasp_force"][0] - x[self._n]) * self._inv_force_time_constant]

    def _ds_initial_state(self, y, extra) -> list:
        if "grasp_force" not in extra:
            raise ValueError(
                f"{self.get_name()}: the initial state needs the measured grasp_force "
                "(extra_inputs['grasp_force'])"
            )
        return [float(extra["grasp_force"][0])]


class GraspForceSensor(LeafSystem):
    """Grasping force: F = sum over contacts between the fingers and the object of |f_c|.

    Reads the plant's contact results (point-pair and hydroelastic contacts). The squeezing
    forces of a grasp cancel in a vector sum, so the sensor adds the magnitudes of the
    individual contact forces. A reading of the simulated contact force, as the paper's Close
    MP uses ("the simulated measured grasping force").

    .. pydrake_system::

        name: GraspForceSensor
        input_ports:
        - contact_results
        output_ports:
        - grasp_force
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        finger_bodies: Sequence[Body],
        object_body: Body,
    ):
        """Args: the finalized plant, the finger (link) bodies and the grasped body."""
        super().__init__()
        if not plant.is_finalized():
            raise ValueError("GraspForceSensor: plant: expected a finalized MultibodyPlant")
        if not finger_bodies:
            raise ValueError("GraspForceSensor: finger_bodies: expected at least one body")
        if any(b.index() == object_body.index() for b in finger_bodies):
            raise ValueError("GraspForceSensor: object_body: must not be one of finger_bodies")
        self.set_name("grasp_force_sensor")
        self._finger_indices = {b.index() for b in finger_bodies}
        self._object_index = object_body.index()
        self._finger_geometries = set()
        for b in finger_bodies:
            self._finger_geometries.update(plant.GetCollisionGeometriesForBody(b))
        self._object_geometries = set(plant.GetCollisionGeometriesForBody(object_body))
        self._contact_results = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        self._grasp_force = self.DeclareVectorOutputPort(
            "grasp_force",
            1,
            self._calc_grasp_force,
            prerequisites_of_calc={self._contact_results.ticket()},
        )

    def get_contact_results_input_port(self):
        return self._contact_results

    def get_grasp_force_output_port(self) -> OutputPort:
        return self._grasp_force

    def _calc_grasp_force(self, context, output) -> None:
        results = self._contact_results.Eval(context)
        fingers, obj = self._finger_indices, self._object_index
        total = 0.0
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            if (a in fingers and b == obj) or (b in fingers and a == obj):
                total += float(np.linalg.norm(info.contact_force()))
        finger_geometries, object_geometries = self._finger_geometries, self._object_geometries
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            m, n = surface.id_M(), surface.id_N()
            if (m in finger_geometries and n in object_geometries) or (
                n in finger_geometries and m in object_geometries
            ):
                total += float(np.linalg.norm(info.F_Ac_W().translational()))
        output.SetAtIndex(0, total)
