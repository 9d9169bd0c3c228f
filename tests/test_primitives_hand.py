"""Hand primitives and the grasping force, on small contact plants.

The gripper: two pads on prismatic joints squeeze a free box (no gravity, SAP discrete plant);
the pads are velocity-controlled by the single-task form of paper Eq. 2 (J = I, W_y = a). The
grasping force comes from the plant's contact results.
"""

import numpy as np
import pytest
from pydrake.geometry import Box, HalfSpace
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import FixedOffsetFrame, PrismaticJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from drake_hds.primitives import (
    FingersClosePrimitive,
    FingersConfig,
    FingersOpenPrimitive,
    GraspForceSensor,
    PredictionConfig,
    connect_task_state,
)

PAD_MASS = 0.5  # kg
BOX_MASS = 0.3  # kg
K_V = 100.0  # 1/s, velocity-tracking gain
LAMBDA = 1e-3
FRICTION = CoulombFriction(static_friction=0.8, dynamic_friction=0.6)


def close_config(**overrides):
    kwargs = dict(
        name="fingers_close",
        goal=[0.09, 0.09],  # closed beyond the box faces (contact at q = 0.06)
        gain=4.0,
        max_speed=0.1,
        goal_range=0.09,
        grasp_force=6.0,
        position_weight=0.5,
        force_time_constant=0.2,
        force_error_fraction=0.5,
        # Being stopped by the object is expected of Close: a kinematic error scale large
        # against T_p * max_speed, so that its p is driven by the force term.
        prediction=PredictionConfig(time_constant=0.05, error_scale=0.1),
    )
    kwargs.update(overrides)
    return FingersConfig(**kwargs)


class PadVelocityController(LeafSystem):
    """u = m [c K_V (qdot_des - qdot) - (1 - c) 5 qdot] per pad, c = w / (w + LAMBDA)."""

    def __init__(self):
        super().__init__()
        self._state = self.DeclareVectorInputPort("pad_state", 4)
        self._command = self.DeclareVectorInputPort("task_command", 2)
        self._weight = self.DeclareVectorInputPort("command_weight", 1)
        self.DeclareVectorOutputPort("actuation", 2, self._calc)

    def _calc(self, context, output):
        qdot = self._state.Eval(context)[2:]
        w = self._weight.Eval(context)[0]
        c = w / (w + LAMBDA)
        u = PAD_MASS * (c * K_V * (self._command.Eval(context) - qdot) - (1 - c) * 5.0 * qdot)
        output.SetFromVector(u)


class Gripper:
    def __init__(self, primitive, *, activation=1.0, q0=(0.0, 0.0)):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
        plant.mutable_gravity_field().set_gravity_vector([0, 0, 0])
        self.pads = []
        self.joints = []
        for side, sign in (("left", 1.0), ("right", -1.0)):
            pad = plant.AddRigidBody(
                f"{side}_pad", SpatialInertia.SolidBoxWithMass(PAD_MASS, 0.02, 0.06, 0.06)
            )
            plant.RegisterCollisionGeometry(
                pad, RigidTransform(), Box(0.02, 0.06, 0.06), f"{side}_pad", FRICTION
            )
            frame = plant.AddFrame(
                FixedOffsetFrame(
                    f"{side}_base", plant.world_frame(), RigidTransform([-0.1 * sign, 0, 0])
                )
            )
            joint = plant.AddJoint(
                PrismaticJoint(f"{side}_joint", frame, pad.body_frame(), [sign, 0, 0])
            )
            plant.AddJointActuator(f"{side}_actuator", joint)
            self.pads.append(pad)
            self.joints.append(joint)
        self.box = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(BOX_MASS, *[0.06] * 3))
        plant.RegisterCollisionGeometry(
            self.box, RigidTransform(), Box(0.06, 0.06, 0.06), "box", FRICTION
        )
        plant.Finalize()
        sensor = builder.AddSystem(
            GraspForceSensor(plant, finger_bodies=self.pads, object_body=self.box)
        )
        builder.Connect(plant.get_contact_results_output_port(), sensor.get_input_port())
        # Pad state [q_L, q_R, qdot_L, qdot_R]: the plant's state of the pads' joints.
        selector = builder.AddSystem(PadState(plant, self.joints))
        builder.Connect(plant.get_state_output_port(), selector.get_input_port())
        builder.AddSystem(primitive)
        connect_task_state(
            builder,
            y=selector.GetOutputPort("q"),
            ydot=selector.GetOutputPort("qdot"),
            primitive=primitive,
        )
        if primitive.get_grasp_input_port() is not None:
            builder.Connect(sensor.get_grasp_output_port(), primitive.get_grasp_input_port())
        source = builder.AddSystem(ConstantVectorSource([activation]))
        builder.Connect(source.get_output_port(), primitive.get_activation_input_port())
        controller = builder.AddSystem(PadVelocityController())
        builder.Connect(selector.GetOutputPort("state"), controller.get_input_port(0))
        builder.Connect(primitive.get_task_command_output_port(), controller.get_input_port(1))
        builder.Connect(primitive.get_command_weight_output_port(), controller.get_input_port(2))
        builder.Connect(controller.get_output_port(), plant.get_actuation_input_port())
        self.logs = {}
        for name, port in [
            ("F", sensor.get_grasp_force_output_port()),
            ("g", primitive.get_goal_distance_output_port()),
            ("p", primitive.get_prediction_error_output_port()),
            ("u", controller.get_output_port()),
            ("q", selector.GetOutputPort("q")),
        ]:
            self.logs[name] = builder.AddSystem(VectorLogSink(port.size(), publish_period=0.005))
            builder.Connect(port, self.logs[name].get_input_port())
        self.plant, self.sensor, self.primitive = plant, sensor, primitive
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        for joint, q in zip(self.joints, q0, strict=True):
            joint.set_translation(self.plant_context, q)
        plant.SetFreeBodyPose(self.plant_context, self.box, RigidTransform())
        self.simulator.Initialize()

    def log(self, name):
        data = self.logs[name].FindLog(self.context)
        return data.sample_times(), data.data()


class PadState(LeafSystem):
    """Selects q, qdot of the pad joints from the plant state."""

    def __init__(self, plant, joints):
        super().__init__()
        nq = plant.num_positions()
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._iq = [j.position_start() for j in joints]
        self._iv = [nq + j.velocity_start() for j in joints]
        self.DeclareVectorOutputPort("q", 2, lambda c, o: o.SetFromVector(self._x(c)[self._iq]))
        self.DeclareVectorOutputPort("qdot", 2, lambda c, o: o.SetFromVector(self._x(c)[self._iv]))
        self.DeclareVectorOutputPort(
            "state", 4, lambda c, o: o.SetFromVector(self._x(c)[self._iq + self._iv])
        )

    def _x(self, context):
        return self._state.Eval(context)


def test_grasp_force_sensor_reads_the_weight_of_a_resting_box():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.RegisterCollisionGeometry(
        plant.world_body(),
        HalfSpace.MakePose([0, 0, 1], [0, 0, 0]),
        HalfSpace(),
        "ground",
        FRICTION,
    )
    box = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(1.3, 0.1, 0.1, 0.1))
    plant.RegisterCollisionGeometry(box, RigidTransform(), Box(0.1, 0.1, 0.1), "box", FRICTION)
    plant.Finalize()
    sensor = builder.AddSystem(
        GraspForceSensor(plant, finger_bodies=[plant.world_body()], object_body=box)
    )
    builder.Connect(plant.get_contact_results_output_port(), sensor.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetFreeBodyPose(
        plant.GetMyMutableContextFromRoot(context), box, RigidTransform([0, 0, 0.05])
    )
    simulator.AdvanceTo(1.0)
    sensor_context = sensor.GetMyContextFromRoot(context)
    force = sensor.get_grasp_force_output_port().Eval(sensor_context)[0]
    np.testing.assert_allclose(force, 1.3 * 9.81, rtol=2e-3)
    # The ground (here the "fingers") holds the box's whole weight up: the held load.
    load = sensor.get_held_load_output_port().Eval(sensor_context)[0]
    np.testing.assert_allclose(load, 1.3 * 9.81, rtol=2e-3)


def test_fingers_close_grasps_with_the_configured_force_and_g_reaches_zero():
    config = close_config()
    gripper = Gripper(FingersClosePrimitive(config))
    gripper.simulator.AdvanceTo(1.5)
    t, F = gripper.log("F")
    _, g = gripper.log("g")
    _, u = gripper.log("u")
    _, q = gripper.log("q")
    F, g = F[0], g[0]
    # At rest, each pad pushes on the box with its actuator force: the sensor sees their sum.
    np.testing.assert_allclose(F[-1], np.sum(np.abs(u[:, -1])), rtol=1e-2)
    assert F[-1] > config.grasp_force
    # g against its definition from the logged q and F.
    g_q = np.minimum(1.0, np.linalg.norm(np.array(config.goal)[:, None] - q, axis=0) / 0.09)
    g_F = np.maximum(0.0, 1.0 - F / 6.0)
    np.testing.assert_allclose(g, g_F * (1 - 0.5 * (1 - g_q)), atol=1e-9)
    assert g[0] == pytest.approx(1.0) and g[-1] == 0.0
    # Before contact the closure alone lowers g (but not below 1 - position_weight).
    before_contact = F == 0
    assert np.any(before_contact) and np.min(g[before_contact]) > 0.5 - 1e-9
    assert np.all((gripper.log("p")[1] >= 0) & (gripper.log("p")[1] <= 1))


def test_fingers_close_prediction_error_rises_when_the_object_leaves_the_hand():
    config = close_config()
    gripper = Gripper(FingersClosePrimitive(config))
    gripper.simulator.AdvanceTo(1.5)
    mp_context = gripper.primitive.GetMyContextFromRoot(gripper.context)
    p_port = gripper.primitive.get_prediction_error_output_port()
    assert p_port.Eval(mp_context)[0] < 0.1
    # The object is taken out of the hand (a state reset: 0.2 m up, out of the pads).
    gripper.plant.SetFreeBodyPose(gripper.plant_context, gripper.box, RigidTransform([0, 0, 0.2]))
    t_reset = gripper.context.get_time()
    gripper.simulator.AdvanceTo(t_reset + 0.05)
    assert p_port.Eval(mp_context)[0] > 0.5
    gripper.simulator.AdvanceTo(t_reset + 1.5)
    assert p_port.Eval(mp_context)[0] < 0.1  # F_hat has followed the lost force
    g = gripper.primitive.get_goal_distance_output_port().Eval(mp_context)[0]
    np.testing.assert_allclose(g, 0.5, atol=0.02)  # fingers closed, but no force: not done


def test_fingers_open_opens_and_zero_activation_holds():
    config = close_config(name="fingers_open", goal=[0.0, 0.0])
    gripper = Gripper(FingersOpenPrimitive(config), q0=(0.04, 0.03))
    gripper.simulator.AdvanceTo(2.0)
    _, q = gripper.log("q")
    _, g = gripper.log("g")
    np.testing.assert_allclose(q[:, -1], [0.0, 0.0], atol=1e-3)
    assert np.all(np.diff(g[0]) <= 1e-9) and g[0, -1] < 0.02
    held = Gripper(FingersOpenPrimitive(config), activation=0.0, q0=(0.04, 0.03))
    held.simulator.AdvanceTo(1.0)
    np.testing.assert_allclose(held.log("q")[1][:, -1], [0.04, 0.03], atol=1e-6)


def test_fingers_close_formulas_with_fixed_inputs():
    config = close_config()
    mp = FingersClosePrimitive(config)
    context = mp.CreateDefaultContext()
    q = np.array([0.07, 0.065])
    mp.get_task_state_input_port().FixValue(context, np.concatenate([q, [0.0, 0.0]]))
    mp.get_activation_input_port().FixValue(context, [1.0])
    mp.get_grasp_input_port().FixValue(context, [3.0, 0.0])  # F = 3 N (L unused)
    context.SetContinuousState([0.07, 0.065, 9.0])  # y_hat = y, F_hat = 9 N
    g_q = np.linalg.norm([0.02, 0.025]) / 0.09
    np.testing.assert_allclose(
        mp.get_goal_distance_output_port().Eval(context),
        [(1 - 3.0 / 6.0) * (1 - 0.5 * (1 - g_q))],
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        mp.get_prediction_error_output_port().Eval(context),
        [1.0],  # (9 - 3) / 3 > 1: clipped
    )
    context.SetContinuousState([0.07, 0.065, 4.0])
    np.testing.assert_allclose(
        mp.get_prediction_error_output_port().Eval(context), [(4.0 - 3.0) / 3.0], rtol=1e-12
    )
    np.testing.assert_allclose(
        mp.EvalTimeDerivatives(context).CopyToVector()[2], (3.0 - 4.0) / 0.2, rtol=1e-12
    )


def test_fingers_close_prediction_error_reads_a_drop_of_the_held_load():
    config = close_config(load_error_scale=2.0)
    mp = FingersClosePrimitive(config)
    assert mp.get_grasp_input_port().size() == 2
    context = mp.CreateDefaultContext()
    q = np.array([0.07, 0.065])
    mp.get_task_state_input_port().FixValue(context, np.concatenate([q, [0.0, 0.0]]))
    mp.get_activation_input_port().FixValue(context, [1.0])
    mp.get_grasp_input_port().FixValue(context, [9.0, 0.5])  # F = 9 N, L = 0.5 N
    # y_hat = y, F_hat = F = 9 N (no force error), L_hat = 2 N: (2 - 0.5) / 2.
    context.SetContinuousState([0.07, 0.065, 9.0, 2.0])
    p = mp.get_prediction_error_output_port()
    np.testing.assert_allclose(p.Eval(context), [0.75], rtol=1e-12)
    context.SetContinuousState([0.07, 0.065, 9.0, 6.0])
    np.testing.assert_allclose(p.Eval(context), [1.0])  # a lost load: clipped at 1
    # L_hat lets go of a falling load with load_release_time_constant (0.5 s) ...
    np.testing.assert_allclose(
        mp.EvalTimeDerivatives(context).CopyToVector()[2:], [0.0, (0.5 - 6.0) / 0.5],
        rtol=1e-12,
    )
    context.SetContinuousState([0.07, 0.065, 9.0, 0.2])
    np.testing.assert_allclose(p.Eval(context), [0.0], atol=1e-12)  # a rising load: none
    # ... and follows a rising one with load_rise_time_constant (0.1 s).
    np.testing.assert_allclose(
        mp.EvalTimeDerivatives(context).CopyToVector()[2:], [0.0, (0.5 - 0.2) / 0.1],
        rtol=1e-12,
    )
    # L_hat starts at the measured load.
    np.testing.assert_allclose(
        mp.InitialState(np.concatenate([q, [0.0, 0.0]]), [9.0, 0.5])[2:], [9.0, 0.5]
    )


@pytest.mark.parametrize(
    "overrides, message",
    [
        (dict(load_error_scale=0.0), r"FingersConfig.load_error_scale: expected a finite"),
        (dict(load_rise_time_constant=0.0),
         r"FingersConfig.load_rise_time_constant: expected a finite"),
        (dict(load_release_time_constant=-1.0),
         r"FingersConfig.load_release_time_constant: expected a finite"),
        (dict(grasp_force=0.0), r"FingersConfig.grasp_force: expected a finite number > 0"),
        (
            dict(position_weight=1.0),
            r"FingersConfig.position_weight: expected a number in \[0, 1\)",
        ),
        (dict(force_time_constant=-1.0), r"FingersConfig.force_time_constant: expected a finite"),
        (dict(force_error_fraction=0.0), r"FingersConfig.force_error_fraction: expected a finite"),
        (dict(goal=[]), r"FingersConfig.goal: expected a non-empty list"),
        (dict(max_speed=0.0), r"FingersConfig.max_speed: expected a finite number > 0"),
    ],
)
def test_bad_fingers_config_raises_its_message(overrides, message):
    with pytest.raises(ValueError, match=message):
        FingersClosePrimitive(close_config(**overrides))
    with pytest.raises(ValueError, match=message):
        FingersOpenPrimitive(close_config(**overrides))


def test_grasp_force_sensor_rejects_bad_bodies():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    box = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    with pytest.raises(ValueError, match="plant: expected a finalized MultibodyPlant"):
        GraspForceSensor(plant, finger_bodies=[plant.world_body()], object_body=box)
    plant.Finalize()
    with pytest.raises(ValueError, match="finger_bodies: expected at least one body"):
        GraspForceSensor(plant, finger_bodies=[], object_body=box)
    with pytest.raises(ValueError, match="object_body: must not be one of finger_bodies"):
        GraspForceSensor(plant, finger_bodies=[box], object_body=box)
