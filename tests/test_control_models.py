"""A small serial arm with a two-joint gripper and a free box, for the control and
task-coordinate tests (independent of the WAM model), plus checks of the model itself.

Arm: six revolute joints (axes z, y, y, x, y, z) with offset links, so that every Jacobian
column is different; joint damping on two joints; effort limits on every actuator. Gripper:
two revolute finger joints on the last link. Object: a free box (6 velocities).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.framework import DiagramBuilder

ARM_JOINTS = ("j1", "j2", "j3", "j4", "j5", "j6")
HAND_JOINTS = ("f1", "f2")

# (name, parent, child, origin xyz, axis, lower, upper, effort, damping)
_JOINTS = (
    ("j1", "base", "l1", "0 0 0.10", "0 0 1", -2.6, 2.6, 60.0, 0.2),
    ("j2", "l1", "l2", "0 0.02 0.15", "0 1 0", -2.0, 2.0, 80.0, 0.0),
    ("j3", "l2", "l3", "0.03 0 0.40", "0 1 0", -2.8, 2.8, 50.0, 0.0),
    ("j4", "l3", "l4", "0 -0.02 0.30", "1 0 0", -1.5, 1.5, 25.0, 0.1),
    ("j5", "l4", "l5", "0.02 0 0.10", "0 1 0", -1.6, 1.6, 10.0, 0.0),
    ("j6", "l5", "l6", "0 0.01 0.08", "0 0 1", -3.0, 3.0, 5.0, 0.0),
    ("f1", "l6", "f1_link", "0 0.04 0.05", "1 0 0", -0.1, 1.5, 4.0, 0.0),
    ("f2", "l6", "f2_link", "0 -0.04 0.05", "-1 0 0", -0.1, 1.5, 4.0, 0.0),
)
# (name, mass, com xyz, ixx, iyy, izz)
_LINKS = (
    ("l1", 4.0, "0 0.01 0.08", 0.030, 0.030, 0.010),
    ("l2", 3.0, "0.01 0 0.20", 0.050, 0.050, 0.005),
    ("l3", 2.0, "0 -0.01 0.15", 0.020, 0.020, 0.003),
    ("l4", 1.0, "0.01 0 0.05", 0.004, 0.004, 0.002),
    ("l5", 0.6, "0 0.01 0.04", 0.001, 0.001, 0.0008),
    ("l6", 0.5, "0 0 0.03", 0.0008, 0.0008, 0.0006),
    ("f1_link", 0.05, "0 0 0.03", 2e-5, 2e-5, 5e-6),
    ("f2_link", 0.05, "0 0 0.03", 2e-5, 2e-5, 5e-6),
)


def arm_urdf() -> str:
    parts = ['<?xml version="1.0"?>', '<robot name="test_arm">', '  <link name="base"/>']
    for name, mass, com, ixx, iyy, izz in _LINKS:
        parts.append(
            f'  <link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{0.05 * izz:.3g}" '
            f'ixz="{-0.03 * izz:.3g}" iyz="{0.02 * izz:.3g}"/></inertial></link>'
        )
    for name, parent, child, xyz, axis, lo, hi, effort, damping in _JOINTS:
        parts.append(
            f'  <joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0.1 -0.05 0.2"/>'
            f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="{effort}" '
            f'velocity="3"/><dynamics damping="{damping}"/></joint>'
        )
        parts.append(
            f'  <transmission type="SimpleTransmission" name="{name}_tr">'
            f'<actuator name="{name}_motor"/><joint name="{name}"/>'
            f"<mechanicalReduction>1</mechanicalReduction></transmission>"
        )
    parts.append("</robot>")
    return "\n".join(parts)


def add_test_scene(plant: MultibodyPlant):
    """Adds the arm (welded at the world origin) and a free box; returns (arm, box body)."""
    (arm,) = Parser(plant).AddModelsFromString(arm_urdf(), "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", arm))
    box_instance = plant.AddModelInstance("box")
    box = plant.AddRigidBody(
        "box",
        box_instance,
        SpatialInertia(
            mass=0.4, p_PScm_E=np.zeros(3), G_SP_E=UnitInertia.SolidBox(0.04, 0.15, 0.22)
        ),
    )
    return arm, box


def make_test_plant(time_step: float = 0.0):
    """A finalized plant (own Diagram-free) of the test scene; returns (plant, arm, box)."""
    plant = MultibodyPlant(time_step)
    arm, box = add_test_scene(plant)
    plant.Finalize()
    return plant, arm, box


def make_test_diagram_plant(time_step: float = 1e-3):
    """Builder with a plant + scene graph of the test scene; returns (builder, plant, arm, box)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=time_step)
    arm, box = add_test_scene(plant)
    plant.Finalize()
    return builder, plant, arm, box


def hand_frame(plant: MultibodyPlant):
    return plant.GetBodyByName("l6").body_frame()


def random_state(plant: MultibodyPlant, rng: np.random.Generator, speed: float = 1.0):
    """A random state inside the joint limits (box pose and twist random too)."""
    context = plant.CreateDefaultContext()
    lo = plant.GetPositionLowerLimits()
    hi = plant.GetPositionUpperLimits()
    q = plant.GetPositions(context)
    finite = np.isfinite(lo) & np.isfinite(hi)
    q[finite] = lo[finite] + (hi[finite] - lo[finite]) * rng.uniform(0.15, 0.85, finite.sum())
    plant.SetPositions(context, q)
    box = plant.GetBodyByName("box")
    quat = rng.normal(size=4)
    plant.SetFreeBodyPose(
        context,
        box,
        RigidTransform(Quaternion(quat / np.linalg.norm(quat)), rng.uniform(-0.5, 0.5, 3)),
    )
    plant.SetVelocities(context, speed * rng.normal(size=plant.num_velocities()))
    return plant.GetPositionsAndVelocities(context)


def test_model_has_expected_structure():
    plant, arm, box = make_test_plant()
    assert plant.num_velocities() == len(ARM_JOINTS) + len(HAND_JOINTS) + 6
    assert plant.num_actuators() == len(ARM_JOINTS) + len(HAND_JOINTS)
    limits = [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    np.testing.assert_allclose(limits, [j[7] for j in _JOINTS], rtol=0, atol=0)
    damping = [plant.GetJointByName(j[0]).default_damping() for j in _JOINTS]
    np.testing.assert_allclose(damping, [j[8] for j in _JOINTS], rtol=0, atol=0)


def _barrier(s):
    """The joint-limit barrier gradient per unit margin, written out scalar by scalar."""
    if s <= 0.0:
        return 0.0
    if s <= 0.95:
        return s / (1.0 - s)
    return 0.95 / 0.05 + (s - 0.95) / 0.05**2


def limit_gradient(q, lower, upper, m):
    """The joint-limit gradient of the controller's null space, written out independently."""
    return np.array(
        [
            m * _barrier((qi - (hi - m)) / m) - m * _barrier(((lo + m) - qi) / m)
            for qi, lo, hi in zip(q, lower, upper, strict=True)
        ]
    )
