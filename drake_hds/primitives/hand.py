"""The hand's force sensing: the grasping force and the held load of the fingers on an object.

The hand primitives themselves (Fingers Open, Fingers Close) are
:func:`~drake_hds.primitives.FingersOpenPrimitive` and
:func:`~drake_hds.primitives.FingersClosePrimitive`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import Body
from pydrake.systems.framework import LeafSystem, OutputPort

from drake_hds.instrument import callback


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

    Reads the plant's contact results (point-pair and hydroelastic contacts). ``grasp`` is
    [F, L], what a Fingers Close primitive reads; ``grasp_force`` and ``held_load`` give them
    one by one.

    .. pydrake_system::

        name: GraspForceSensor
        input_ports:
        - contact_results
        output_ports:
        - grasp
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
        # [F, L], computed once per change of the contact results.
        self._grasp = self.DeclareVectorOutputPort(
            "grasp", 2, callback(self, "grasp", self._calc_grasp),
            prerequisites_of_calc={self._contact_results.ticket()},
        )
        prerequisites = {self._grasp.cache_entry().ticket()}
        self._grasp_force = self.DeclareVectorOutputPort(
            "grasp_force", 1, lambda context, output: output.SetAtIndex(
                0, self._grasp.Eval(context)[0]), prerequisites_of_calc=prerequisites
        )
        self._held_load = self.DeclareVectorOutputPort(
            "held_load", 1, lambda context, output: output.SetAtIndex(
                0, self._grasp.Eval(context)[1]), prerequisites_of_calc=prerequisites
        )

    def get_contact_results_input_port(self):
        return self._contact_results

    def get_grasp_output_port(self) -> OutputPort:
        """[F, L]."""
        return self._grasp

    def get_grasp_force_output_port(self) -> OutputPort:
        return self._grasp_force

    def get_held_load_output_port(self) -> OutputPort:
        return self._held_load

    def _calc_grasp(self, context, output) -> None:
        forces = self._finger_forces_on_object(context)
        output.SetFromVector([
            float(sum(np.linalg.norm(f) for f in forces)),
            max(0.0, float(sum(f[2] for f in forces))),
        ])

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
