"""The orientation attractor on a free rigid body (a sphere, no gravity, continuous plant).

The task coordinate is the project's RelativeOrientation (body B in the world frame): y is
the quaternion of R_WB, ydot = w_WB_W, which for a free body is the first three generalized
velocities. The body is driven by tau = I K_V c (ydot_des - w), the single-task Eq. 2.
"""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from drake_hds.primitives import (
    OrientationAttractorConfig,
    OrientationAttractorPrimitive,
    connect_task_state,
)
from drake_hds.primitives.laws import rotation_vector_between
from drake_hds.primitives.task_coordinates import RelativeOrientation, TaskCoordinateSystem

INERTIA = 0.4 * 1.0 * 0.1**2  # solid sphere, 1 kg, r = 0.1 m
K_V = 40.0
LAMBDA = 1e-3


class AngularVelocityController(LeafSystem):
    def __init__(self, plant):
        super().__init__()
        self._nq = plant.num_positions()
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._command = self.DeclareVectorInputPort("task_command", 3)
        self._weight = self.DeclareVectorInputPort("command_weight", 1)
        self.DeclareVectorOutputPort("generalized_force", 6, self._calc)

    def _calc(self, context, output):
        w = self._state.Eval(context)[self._nq : self._nq + 3]
        a = self._weight.Eval(context)[0]
        c = a / (a + LAMBDA)
        tau = INERTIA * (c * K_V * (self._command.Eval(context) - w) - (1 - c) * 5.0 * w)
        output.SetFromVector(np.concatenate([tau, np.zeros(3)]))


def goal_quaternion():
    return RotationMatrix(RollPitchYaw(0.3, -0.5, 0.9)).ToQuaternion().wxyz()


class SpinningBody:
    def __init__(self, config, *, activation=1.0):
        builder = DiagramBuilder()
        plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
        plant.mutable_gravity_field().set_gravity_vector([0, 0, 0])
        self.body = plant.AddRigidBody("body", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
        plant.Finalize()
        coordinate = RelativeOrientation(
            plant, name="orientation", frame_A=plant.world_frame(), frame_B=self.body.body_frame()
        )
        coordinate_system = builder.AddSystem(TaskCoordinateSystem(plant, coordinate))
        builder.Connect(
            plant.get_state_output_port(), coordinate_system.get_plant_state_input_port()
        )
        self.mp = builder.AddSystem(OrientationAttractorPrimitive(config))
        connect_task_state(
            builder,
            y=coordinate_system.get_y_output_port(),
            ydot=coordinate_system.get_ydot_output_port(),
            primitive=self.mp,
        )
        source = builder.AddSystem(ConstantVectorSource([activation]))
        builder.Connect(source.get_output_port(), self.mp.get_activation_input_port())
        controller = builder.AddSystem(AngularVelocityController(plant))
        builder.Connect(plant.get_state_output_port(), controller.get_input_port(0))
        builder.Connect(self.mp.get_task_command_output_port(), controller.get_input_port(1))
        builder.Connect(self.mp.get_command_weight_output_port(), controller.get_input_port(2))
        builder.Connect(
            controller.get_output_port(), plant.get_applied_generalized_force_input_port()
        )
        self.logs = {}
        for name, port in [
            ("g", self.mp.get_goal_distance_output_port()),
            ("p", self.mp.get_prediction_error_output_port()),
        ]:
            self.logs[name] = builder.AddSystem(VectorLogSink(1, publish_period=0.005))
            builder.Connect(port, self.logs[name].get_input_port())
        self.plant = plant
        self.simulator = Simulator(builder.Build())
        self.simulator.get_mutable_integrator().set_target_accuracy(1e-7)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.simulator.Initialize()

    def R_WB(self):
        return self.plant.GetFreeBodyPose(self.plant_context, self.body).rotation()

    def log(self, name):
        data = self.logs[name].FindLog(self.context)
        return data.sample_times(), data.data()[0]


def test_rotation_vector_matches_the_task_coordinate_rotation_error():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q_from, q_to = rng.standard_normal((2, 4))
        np.testing.assert_allclose(
            rotation_vector_between(q_from, q_to),
            RelativeOrientation.RotationError(q_from, q_to),
            atol=1e-10,
        )
    q = goal_quaternion()
    np.testing.assert_allclose(rotation_vector_between(q, -q), np.zeros(3), atol=1e-15)


def test_orientation_attractor_turns_the_body_to_its_goal_and_adapts_to_a_twist():
    config = OrientationAttractorConfig(name="orient", goal=list(goal_quaternion()), gain=3.0)
    body = SpinningBody(config)
    body.simulator.AdvanceTo(3.0)
    R_goal = RotationMatrix(RollPitchYaw(0.3, -0.5, 0.9))
    angle = (R_goal.inverse() @ body.R_WB()).ToAngleAxis().angle()
    assert angle < 1e-3
    t, g = body.log("g")
    assert np.all(np.diff(g) <= 1e-9) and g[0] > 0.3 and g[-1] < 1e-3
    _, p = body.log("p")
    assert np.max(p) < 0.3
    # A sudden twist of 30 degrees (a state reset of the body's pose).
    twist = RotationMatrix(RollPitchYaw(0.0, 0.0, np.radians(30.0)))
    body.plant.SetFreeBodyPose(
        body.plant_context, body.body, RigidTransform(twist @ body.R_WB(), np.zeros(3))
    )
    t_reset = body.context.get_time()
    body.simulator.AdvanceTo(6.0)
    t, p = body.log("p")
    assert np.max(p[(t > t_reset) & (t <= t_reset + 0.05)]) > 0.5
    assert np.max(p[t > t_reset + 1.0]) < 0.1
    angle = (R_goal.inverse() @ body.R_WB()).ToAngleAxis().angle()
    assert angle < 1e-3


def test_orientation_outputs_match_their_definitions():
    config = OrientationAttractorConfig(goal=[2.0, 0.0, 0.0, 0.0], gain=2.0, max_speed=0.5)
    mp = OrientationAttractorPrimitive(config)
    assert (mp.num_y, mp.num_ydot) == (4, 3)
    context = mp.CreateDefaultContext()
    y = RotationMatrix(RollPitchYaw(0.0, 0.0, 0.2)).ToQuaternion().wxyz()  # 0.2 rad about z
    w = np.array([0.0, 0.1, 0.0])
    mp.get_task_state_input_port().FixValue(context, np.concatenate([y, w]))
    mp.get_activation_input_port().FixValue(context, [1.0])
    context.SetContinuousState(y)
    np.testing.assert_allclose(
        mp.get_task_command_output_port().Eval(context), [0.0, 0.0, -0.4], atol=1e-12
    )
    np.testing.assert_allclose(mp.get_goal_distance_output_port().Eval(context), [0.2 / np.pi])
    np.testing.assert_allclose(mp.get_prediction_error_output_port().Eval(context), [0.0])
    # y_hat rate: quaternion kinematics of the commanded angular velocity (in A).
    R = RotationMatrix(RollPitchYaw(0.0, 0.0, 0.2))
    dt = 1e-7
    R_next = RotationMatrix(RollPitchYaw(0.0, 0.0, 0.2 - 0.4 * dt))
    expected = (R_next.ToQuaternion().wxyz() - R.ToQuaternion().wxyz()) / dt
    np.testing.assert_allclose(mp.EvalTimeDerivatives(context).CopyToVector(), expected, atol=1e-6)


@pytest.mark.parametrize(
    "overrides, message",
    [
        (dict(goal=[1.0, 0.0, 0.0]), r"OrientationAttractorConfig.goal: expected a list of 4"),
        (dict(goal=[0.0, 0.0, 0.0, 0.0]), r"OrientationAttractorConfig.goal: expected a non-zero"),
        (dict(gain=-1.0), r"OrientationAttractorConfig.gain: expected a finite number > 0"),
        (dict(max_speed=0.0), r"OrientationAttractorConfig.max_speed: expected a finite"),
    ],
)
def test_bad_orientation_config_raises_its_message(overrides, message):
    with pytest.raises(ValueError, match=message):
        OrientationAttractorPrimitive(OrientationAttractorConfig(**overrides))
