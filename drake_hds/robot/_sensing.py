"""Readings a controller needs: the hand's contact forces on an object and the wrist
force/torque sensor."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import Context

from drake_hds.robot._scene import RobotScene


def hand_contact_forces(scene: RobotScene, plant_context: Context,
                        body: RigidBody) -> dict[str, np.ndarray]:
    """Contact force on ``body`` (an object, e.g. ``scene.objects["book"]``) from each hand body
    touching it, from the contact results.

    Reads ``plant.get_contact_results_output_port()`` (hydroelastic and point contacts).

    Args:
        scene: the robot scene.
        plant_context: a context of ``scene.plant`` (e.g. ``GetMyContextFromRoot``).
        body: the body the forces act on.

    Returns:
        hand body name -> f_B_W (3,), N: the force the hand body applies on ``body``, in the
        world frame.  Bodies not in contact are absent.
    """
    plant = scene.plant
    results = plant.get_contact_results_output_port().Eval(plant_context)
    inspector = scene.scene_graph.model_inspector()
    hand_bodies = {
        plant.get_body(b).index(): plant.get_body(b).name()
        for b in plant.GetBodyIndices(scene.hand)
    }
    target = body.index()
    forces: dict[str, np.ndarray] = {}

    def add(body_a, body_b, f_Bc_W_on_b: np.ndarray) -> None:
        # f_Bc_W_on_b: force on body_b; the force on body_a is its negative.
        if body_b == target and body_a in hand_bodies:
            name, f = hand_bodies[body_a], f_Bc_W_on_b
        elif body_a == target and body_b in hand_bodies:
            name, f = hand_bodies[body_b], -f_Bc_W_on_b
        else:
            return
        forces[name] = forces.get(name, np.zeros(3)) + f

    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        # contact_force() is the force on body B.
        add(info.bodyA_index(), info.bodyB_index(), np.asarray(info.contact_force()))
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        body_m = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_M())).index()
        body_n = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_N())).index()
        # F_Ac_W is the spatial force on the body of geometry M; the force on N's body is
        # its negative.
        add(body_m, body_n, -np.asarray(info.F_Ac_W().translational()))
    return forces


def wrist_wrench_in_world(scene: RobotScene, plant_context: Context) -> SpatialForce:
    """The wrist force/torque sensor reading, expressed in the world frame.

    It is the reaction of ``scene.wrist_ft_joint``: the spatial force the sensor body applies
    on the hand base, about the origin of the joint's child frame (the hand base frame W),
    rotated into world axes.  For a hand at rest it is the hand's weight plus what the hand
    holds, upwards.
    """
    plant = scene.plant
    reactions = plant.get_reaction_forces_output_port().Eval(plant_context)
    F_Jc_Jc = reactions[int(scene.wrist_ft_joint.index())]
    R_WJc = scene.wrist_ft_joint.frame_on_child().CalcPoseInWorld(plant_context).rotation()
    return F_Jc_Jc.Rotate(R_WJc)
