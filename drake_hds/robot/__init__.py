"""The Barrett WAM 7-DoF arm with a BarrettHand BH8-280 in a discrete (SAP) MultibodyPlant.

Models live in the project's ``models/`` directory and resolve as ``package://drake_hds/...``:
``wam/wam7.sdf``, ``barrett_hand/bh280.sdf`` (with the wrist force/torque sensor body),
``scene/{table,book,obstacle_box}.sdf`` and the scenes ``scenes/*.dmd.yaml``.

- :func:`add_robot_scene` builds plant + scene graph from a scene and returns :class:`RobotScene`,
  the named handles a controller needs.
- :func:`set_robot_configuration` / :func:`set_default_robot_configuration` set the arm and hand
  (with the coupled hand joints consistent).
"""

from drake_hds.robot._scene import (
    HAND_COUPLINGS,
    MODELS_DIR,
    SCENES,
    RobotScene,
    add_robot_scene,
    default_plant_config,
    hand_coupling_matrix,
    resolve_scene_file,
    set_default_robot_configuration,
    set_robot_configuration,
)

__all__ = [
    "HAND_COUPLINGS",
    "MODELS_DIR",
    "SCENES",
    "RobotScene",
    "add_robot_scene",
    "default_plant_config",
    "hand_coupling_matrix",
    "resolve_scene_file",
    "set_default_robot_configuration",
    "set_robot_configuration",
]
