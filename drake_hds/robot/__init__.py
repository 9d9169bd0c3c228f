"""The Barrett WAM 7-DoF arm with a BarrettHand BH8-280 in a discrete (SAP) MultibodyPlant.

Models live in the project's ``models/`` directory and resolve as ``package://drake_hds/...``:
``wam/wam7.sdf``, ``barrett_hand/bh280.sdf`` (with the wrist force/torque sensor body),
``scene/*.sdf`` (the table, the objects, obstacles) and the scenes ``scenes/*.dmd.yaml``.

- :func:`add_robot_scene` builds plant + scene graph from a scene and returns
  :class:`RobotScene`, the named handles a controller needs (the scene's objects among
  them).  :class:`HandContact` says how the hand's pads touch an object: point contacts by
  default, compliant hydroelastic in the ``<scene>_hydroelastic`` variants
  (:data:`HAND_CONTACTS`).
- :func:`measure_reach`: how far the hand gets from the shoulder (:class:`Reach`), for the
  responsibilities that fall off beyond it.
- :func:`set_robot_configuration` / :func:`set_default_robot_configuration` set the arm and hand
  (with the coupled hand joints consistent); :func:`solve_arm_ik` solves for a hand pose.
- :data:`POSTURES`: named arm postures; :data:`READY_Q_ARM`, the book-independent ready posture
  every scene starts in (``RobotScene.nominal_q_arm``); :data:`FRONTAL_PRE_GRASP_Q_ARM`, the
  frontal pre-grasp of the book_upright scene (for controller tests).
- :class:`JointPdController`: joint-space PD with gravity compensation on the 11 actuators.
- :func:`hand_contact_forces` (on an object), :func:`wrist_wrench_in_world`: contact and wrist F/T
  readings.
- :func:`frontal_grasp_plan`, :func:`add_frontal_grasp_demo`: a joint-space grasp-and-lift of
  the upright book, the check that the plant holds it by friction.
"""

from drake_hds.robot._control import JointPdController, JointPdGains, add_joint_pd_controller
from drake_hds.robot._demo import GraspPlanConfig, add_frontal_grasp_demo, frontal_grasp_plan
from drake_hds.robot._ik import solve_arm_ik
from drake_hds.robot._reach import Reach, measure_reach
from drake_hds.robot._scene import (
    DEFAULT_HAND_CONTACT,
    FRONTAL_PRE_GRASP_Q_ARM,
    HAND_CONTACTS,
    HAND_COUPLINGS,
    HAND_PAD_RESOLUTION_HINTS,
    MODELS_DIR,
    POSTURES,
    READY_Q_ARM,
    SCENES,
    HandContact,
    RobotScene,
    add_robot_scene,
    default_plant_config,
    hand_coupling_matrix,
    hand_pad_geometries,
    resolve_scene,
    resolve_scene_file,
    scene_names,
    set_default_robot_configuration,
    set_robot_configuration,
)
from drake_hds.robot._sensing import hand_contact_forces, wrist_wrench_in_world

__all__ = [
    "DEFAULT_HAND_CONTACT",
    "FRONTAL_PRE_GRASP_Q_ARM",
    "HAND_CONTACTS",
    "HAND_COUPLINGS",
    "HAND_PAD_RESOLUTION_HINTS",
    "MODELS_DIR",
    "POSTURES",
    "READY_Q_ARM",
    "SCENES",
    "GraspPlanConfig",
    "HandContact",
    "JointPdController",
    "JointPdGains",
    "Reach",
    "RobotScene",
    "add_frontal_grasp_demo",
    "add_joint_pd_controller",
    "add_robot_scene",
    "default_plant_config",
    "frontal_grasp_plan",
    "hand_contact_forces",
    "hand_coupling_matrix",
    "hand_pad_geometries",
    "resolve_scene",
    "resolve_scene_file",
    "measure_reach",
    "scene_names",
    "set_default_robot_configuration",
    "set_robot_configuration",
    "solve_arm_ik",
    "wrist_wrench_in_world",
]
