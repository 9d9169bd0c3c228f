"""Hand primitives: Fingers Open, Fingers Close (with the grasping force), and a force sensor."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import Body
from pydrake.systems.framework import LeafSystem, OutputPort, ValueProducer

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

    With ``load_error_scale`` set, the input ``held_load`` L (the fingers' upward force on the
    object, :class:`GraspForceSensor`) and the load it expects, L_hat (which follows a rising
    L with ``load_rise_time_constant`` and a falling one with the longer
    ``load_release_time_constant``), add (L_hat - L) / load_error_scale to p: a slip that
    keeps the fingers on the object but drops it out of their hold.

    .. pydrake_system::

        name: FingersClosePrimitive
        input_ports:
        - activation
        - task_state
        - grasp_force
        - held_load (with load_error_scale)
        output_ports:
        - task_command
        - command_weight
        - goal_distance
        - responsibility
        - prediction_error
        - y_hat
        - state

    Continuous state: [y_hat (n); F_hat (1); L_hat (1, with load_error_scale)]. F_hat and
    L_hat start at the measured F and L.
    """

    def __init__(self, config: FingersConfig):
        config.validate()
        self._inv_grasp_force = 1.0 / float(config.grasp_force)
        self._position_weight = float(config.position_weight)
        self._inv_force_time_constant = 1.0 / float(config.force_time_constant)
        self._inv_force_error = 1.0 / (config.force_error_fraction * config.grasp_force)
        self._reads_load = config.load_error_scale is not None
        self._inv_load_error = 1.0 / config.load_error_scale if self._reads_load else 0.0
        self._inv_load_rise = 1.0 / float(config.load_rise_time_constant)
        self._inv_load_release = 1.0 / float(config.load_release_time_constant)
        extra_inputs = [("grasp_force", 1)] + ([("held_load", 1)] if self._reads_load else [])
        super().__init__(
            config.as_attractor(),
            ds_initial_state=[0.0] * len(extra_inputs),
            extra_inputs=extra_inputs,
            prediction_uses_extra_inputs=True,
        )
        self._grasp_force = self.get_extra_input_port("grasp_force")

    def get_grasp_force_input_port(self):
        return self._grasp_force

    def get_held_load_input_port(self):
        """The held load L [N]; only with ``load_error_scale``."""
        return self.get_extra_input_port("held_load")

    def _raw_goal_distance(self, goal, y, x, extra):
        g_q = sm.minimum(1.0, super()._raw_goal_distance(goal, y, x, extra))
        F = extra["grasp_force"][0]
        g_F = sm.maximum(0.0, 1.0 - F * self._inv_grasp_force)
        return g_F * (1.0 - self._position_weight * (1.0 - g_q))

    def _sensed(self, extra) -> list:
        """[F] or [F, L]: the sensed values that F_hat (and L_hat) follow."""
        sensed = [extra["grasp_force"][0]]
        if self._reads_load:
            sensed.append(extra["held_load"][0])
        return sensed

    def _extra_prediction_error(self, x, extra):
        n = self._n
        p_F = (x[n] - extra["grasp_force"][0]) * self._inv_force_error
        if not self._reads_load:
            return p_F
        return sm.maximum(p_F, (x[n + 1] - extra["held_load"][0]) * self._inv_load_error)

    def _ds_derivatives(self, goal, y, ydot, x, a, extra) -> list:
        n = self._n
        sensed = self._sensed(extra)
        rates = [(sensed[0] - x[n]) * self._inv_force_time_constant]
        if self._reads_load:  # L_hat follows a rise quickly, lets go of a fall slowly
            d = sensed[1] - x[n + 1]
            rates.append(sm.maximum(d, 0.0) * self._inv_load_rise
                         + sm.minimum(d, 0.0) * self._inv_load_release)
        return rates

    def _ds_initial_state(self, y, extra) -> list:
        for name in self.extra_input_names():
            if name not in extra:
                raise ValueError(
                    f"{self.get_name()}: the initial state needs the measured {name} "
                    f"(extra_inputs['{name}'])"
                )
        return [float(v) for v in self._sensed(extra)]


class GraspForceSensor(LeafSystem):
    """Grasping force and held load of the fingers on an object, from the contact results.

    - ``grasp_force`` F = sum over contacts between the fingers and the object of |f_c|. The
      squeezing forces of a grasp cancel in a vector sum, so the sensor adds the magnitudes
      of the individual contact forces. A reading of the simulated contact force, as the
      paper's Close MP uses ("the simulated measured grasping force").
    - ``held_load`` L = max(0, e_z . sum_c f_c): the upward part of the net force of the
      fingers on the object [N], its weight (plus its inertia) while the hand holds it up,
      about 0 while the object stands on the table. What a wrist force sensor would see of
      the object; it drops when the object slips out of the fingers, even while they still
      touch it.

    Reads the plant's contact results (point-pair and hydroelastic contacts).

    .. pydrake_system::

        name: GraspForceSensor
        input_ports:
        - contact_results
        output_ports:
        - grasp_force
        - held_load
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
        # [F, L], computed once per change of the contact results for both outputs.
        self._sensed = self.DeclareCacheEntry(
            description="grasp force and held load",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(np.zeros(2)).Clone, calc=self._calc_sensed
            ),
            prerequisites_of_calc={self._contact_results.ticket()},
        )
        prerequisites = {self._sensed.ticket()}
        self._grasp_force = self.DeclareVectorOutputPort(
            "grasp_force", 1, lambda context, output: output.SetAtIndex(
                0, self._sensed.Eval(context)[0]), prerequisites_of_calc=prerequisites
        )
        self._held_load = self.DeclareVectorOutputPort(
            "held_load", 1, lambda context, output: output.SetAtIndex(
                0, self._sensed.Eval(context)[1]), prerequisites_of_calc=prerequisites
        )

    def get_contact_results_input_port(self):
        return self._contact_results

    def get_grasp_force_output_port(self) -> OutputPort:
        return self._grasp_force

    def get_held_load_output_port(self) -> OutputPort:
        return self._held_load

    def _calc_sensed(self, context, value) -> None:
        forces = self._finger_forces_on_object(context)
        value.set_value(np.array([
            float(sum(np.linalg.norm(f) for f in forces)),
            max(0.0, float(sum(f[2] for f in forces))),
        ]))

    def _finger_forces_on_object(self, context) -> list[np.ndarray]:
        """The force of each finger contact on the object, in the world frame."""
        results = self._contact_results.Eval(context)
        fingers, obj = self._finger_indices, self._object_index
        forces = []
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            # contact_force() is the force on body B.
            if a in fingers and b == obj:
                forces.append(info.contact_force())
            elif b in fingers and a == obj:
                forces.append(-info.contact_force())
        finger_geometries, object_geometries = self._finger_geometries, self._object_geometries
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            m, n = surface.id_M(), surface.id_N()
            # F_Ac_W() is the force on the body of geometry M.
            if m in object_geometries and n in finger_geometries:
                forces.append(info.F_Ac_W().translational())
            elif m in finger_geometries and n in object_geometries:
                forces.append(-info.F_Ac_W().translational())
        return forces
