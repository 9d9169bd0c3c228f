"""Task coordinates: y, J and Jdot v against finite differences of y along a trajectory.

The trajectory has constant generalized acceleration vdot and is obtained by integrating
qdot = N(q) v with a fine RK4, so the finite differences of CalcY are computed independently
of the Jacobian and bias code under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from test_control_models import HAND_JOINTS, hand_frame, make_test_plant, random_state

from drake_hds.primitives.task_coordinates import (
    HeightAboveSurface,
    HeightAboveTable,
    JointPositions,
    OrientationInHeadingFrame,
    OrientationInReference,
    PositionInHeadingFrame,
    RelativeOrientation,
    RelativePosition,
    TaskCoordinateSystem,
    TaskKinematics,
)

BOX_CORNERS = [
    [sx * 0.02, sy * 0.075, sz * 0.11] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)
]


def _positions_along(plant, x0, vdot, t, steps=40):
    """q(t) for v(t) = v0 + vdot t, integrating qdot = N(q) v with RK4 from 0 to t."""
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    q = x0[:nq].copy()
    v0 = x0[nq:]

    def qdot(q, s):
        plant.SetPositions(context, q)
        return plant.MapVelocityToQDot(context, v0 + vdot * s)

    dt = t / steps
    s = 0.0
    for _ in range(steps):
        k1 = qdot(q, s)
        k2 = qdot(q + 0.5 * dt * k1, s + 0.5 * dt)
        k3 = qdot(q + 0.5 * dt * k2, s + 0.5 * dt)
        k4 = qdot(q + dt * k3, s + dt)
        q = q + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        s += dt
    return q


def _y_at(plant, coordinate, x0, vdot, t):
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    plant.SetPositions(context, _positions_along(plant, x0, vdot, t))
    plant.SetVelocities(context, x0[nq:] + vdot * t)
    return coordinate.CalcY(plant, context), context


def _coordinates(plant, box):
    box_frame = box.body_frame()
    H = hand_frame(plant)
    return [
        RelativePosition(plant, name="xyz_hand_object", frame_A=box_frame, frame_B=H),
        RelativePosition(
            plant, name="fingertip", frame_A=box_frame, frame_B=H, p_BQ_B=[0.01, -0.02, 0.12]
        ),
        JointPositions(
            plant, name="fingers", joints=[plant.GetJointByName(j) for j in HAND_JOINTS]
        ),
        HeightAboveTable(
            plant, name="box_height", body=box, table_top_height=0.3, p_BQ_B=BOX_CORNERS
        ),
    ]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_vector_coordinates_match_finite_differences(seed):
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    x0 = random_state(plant, rng)
    vdot = rng.normal(size=plant.num_velocities())
    nq = plant.num_positions()
    for coordinate in _coordinates(plant, box):
        y0, context0 = _y_at(plant, coordinate, x0, vdot, 0.0)
        J = coordinate.CalcJacobian(plant, context0)
        bias = coordinate.CalcBias(plant, context0)
        assert J.shape == (coordinate.num_ydot, plant.num_velocities())
        assert y0.shape == (coordinate.num_y,)
        h1 = 1e-4
        y_p, _ = _y_at(plant, coordinate, x0, vdot, h1)
        y_m, _ = _y_at(plant, coordinate, x0, vdot, -h1)
        ydot_fd = (y_p - y_m) / (2 * h1)
        np.testing.assert_allclose(J @ x0[nq:], ydot_fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(
            coordinate.CalcYdot(plant, context0), ydot_fd, rtol=1e-6, atol=1e-7
        )
        h2 = 2e-3
        y_p, _ = _y_at(plant, coordinate, x0, vdot, h2)
        y_m, _ = _y_at(plant, coordinate, x0, vdot, -h2)
        ydotdot_fd = (y_p - 2 * y0 + y_m) / h2**2
        np.testing.assert_allclose(J @ vdot + bias, ydotdot_fd, rtol=1e-4, atol=1e-4)


def _angular_velocity_fd(plant, coordinate, x0, vdot, t, h):
    """w_AB_A at time t from log(R_AB(t + h) R_AB(t - h)^T) / (2 h)."""
    y_p, _ = _y_at(plant, coordinate, x0, vdot, t + h)
    y_m, _ = _y_at(plant, coordinate, x0, vdot, t - h)
    R_p = RotationMatrix(Quaternion(y_p))
    R_m = RotationMatrix(Quaternion(y_m))
    aa = (R_p @ R_m.inverse()).ToAngleAxis()
    return aa.angle() * aa.axis() / (2 * h)


@pytest.mark.parametrize("seed", [3, 4])
def test_orientation_matches_finite_differences(seed):
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    x0 = random_state(plant, rng)
    vdot = rng.normal(size=plant.num_velocities())
    nq = plant.num_positions()
    coordinate = RelativeOrientation(
        plant, name="hand_object_rotation", frame_A=box.body_frame(), frame_B=hand_frame(plant)
    )
    y0, context0 = _y_at(plant, coordinate, x0, vdot, 0.0)
    assert coordinate.num_y == 4 and coordinate.num_ydot == 3
    np.testing.assert_allclose(np.linalg.norm(y0), 1.0, rtol=0, atol=1e-12)
    assert y0[0] >= 0.0
    # y against an independent evaluation of R_AB from the two world poses.
    X_WA = plant.EvalBodyPoseInWorld(context0, box)
    X_WB = hand_frame(plant).CalcPoseInWorld(context0)
    R_AB = X_WA.rotation().inverse() @ X_WB.rotation()
    np.testing.assert_allclose(
        RotationMatrix(Quaternion(y0)).matrix(), R_AB.matrix(), rtol=0, atol=1e-12
    )
    J = coordinate.CalcJacobian(plant, context0)
    bias = coordinate.CalcBias(plant, context0)
    w_fd = _angular_velocity_fd(plant, coordinate, x0, vdot, 0.0, 1e-5)
    np.testing.assert_allclose(J @ x0[nq:], w_fd, rtol=1e-6, atol=1e-6)
    h2 = 1e-3
    alpha_fd = (
        _angular_velocity_fd(plant, coordinate, x0, vdot, h2, 1e-5)
        - _angular_velocity_fd(plant, coordinate, x0, vdot, -h2, 1e-5)
    ) / (2 * h2)
    np.testing.assert_allclose(J @ vdot + bias, alpha_fd, rtol=1e-4, atol=1e-4)


def test_relative_position_against_world_poses():
    plant, _, box = make_test_plant()
    x0 = random_state(plant, np.random.default_rng(7))
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x0)
    p_BQ_B = np.array([0.01, -0.02, 0.12])
    coordinate = RelativePosition(
        plant, name="tip", frame_A=box.body_frame(), frame_B=hand_frame(plant), p_BQ_B=p_BQ_B
    )
    X_WA = plant.EvalBodyPoseInWorld(context, box)
    X_WB = hand_frame(plant).CalcPoseInWorld(context)
    p_AQ_A = X_WA.inverse() @ (X_WB @ p_BQ_B)
    np.testing.assert_allclose(coordinate.CalcY(plant, context), p_AQ_A, rtol=0, atol=1e-12)


def test_height_above_table_is_lowest_corner():
    plant, _, box = make_test_plant()
    context = plant.CreateDefaultContext()
    R_WB = RotationMatrix(RollPitchYaw(0.3, -0.2, 0.5))
    p_WB = np.array([0.4, 0.1, 0.9])
    plant.SetFreeBodyPose(context, box, RigidTransform(R_WB, p_WB))
    coordinate = HeightAboveTable(
        plant, name="h", body=box, table_top_height=0.75, p_BQ_B=BOX_CORNERS
    )
    z = [(p_WB + R_WB @ np.array(c))[2] for c in BOX_CORNERS]
    np.testing.assert_allclose(coordinate.CalcY(plant, context), [min(z) - 0.75], atol=1e-12)


def test_joint_positions_select_joints():
    plant, _, _ = make_test_plant()
    x0 = random_state(plant, np.random.default_rng(8))
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x0)
    joints = [plant.GetJointByName(j) for j in ("f2", "j3")]
    coordinate = JointPositions(plant, name="two", joints=joints)
    expected = [joints[0].get_angle(context), joints[1].get_angle(context)]
    np.testing.assert_allclose(coordinate.CalcY(plant, context), expected, atol=0)
    np.testing.assert_allclose(
        coordinate.CalcYdot(plant, context),
        [joints[0].get_angular_rate(context), joints[1].get_angular_rate(context)],
        atol=0,
    )
    np.testing.assert_allclose(coordinate.CalcBias(plant, context), [0.0, 0.0], atol=0)


def test_rotation_error_drives_to_goal():
    R_AB = RotationMatrix(RollPitchYaw(0.2, 0.4, -0.3))
    R_AG = RotationMatrix(RollPitchYaw(-0.1, 0.3, 0.6))
    err = RelativeOrientation.RotationError(R_AB.ToQuaternion().wxyz(), R_AG.ToQuaternion().wxyz())
    # Turning B by the rotation vector err (expressed in A) lands on G: R_AG = exp(err) R_AB.
    angle = np.linalg.norm(err)
    from pydrake.common.eigen_geometry import AngleAxis

    R_step = RotationMatrix(AngleAxis(angle, err / angle))
    np.testing.assert_allclose((R_step @ R_AB).matrix(), R_AG.matrix(), atol=1e-12)


def test_task_coordinate_system_outputs_match_coordinate():
    plant, _, box = make_test_plant()
    x0 = random_state(plant, np.random.default_rng(9))
    coordinate = RelativePosition(
        plant, name="xyz", frame_A=box.body_frame(), frame_B=hand_frame(plant)
    )
    builder = DiagramBuilder()
    system = builder.AddSystem(TaskCoordinateSystem(plant, coordinate))
    source = builder.AddSystem(ConstantVectorSource(x0))
    builder.Connect(source.get_output_port(), system.get_plant_state_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = system.GetMyContextFromRoot(simulator.get_context())
    plant_context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_context, x0)
    np.testing.assert_allclose(
        system.get_y_output_port().Eval(context),
        coordinate.CalcY(plant, plant_context),
        atol=0,
    )
    np.testing.assert_allclose(
        system.get_ydot_output_port().Eval(context),
        coordinate.CalcJacobian(plant, plant_context) @ x0[plant.num_positions() :],
        atol=1e-15,
    )
    assert system.get_name() == "xyz.task_coordinate"


def test_task_coordinate_system_rejects_nonfinite_state():
    from drake_hds.errors import SimulationDivergedError

    plant, _, box = make_test_plant()
    coordinate = RelativePosition(
        plant, name="xyz", frame_A=box.body_frame(), frame_B=hand_frame(plant)
    )
    system = TaskCoordinateSystem(plant, coordinate)
    context = system.CreateDefaultContext()
    x = np.full(plant.num_positions() + plant.num_velocities(), np.nan)
    system.get_plant_state_input_port().FixValue(context, x)
    with pytest.raises(SimulationDivergedError, match="plant_state input is not finite"):
        system.get_y_output_port().Eval(context)


def test_bad_inputs_raise():
    plant, _, box = make_test_plant()
    other, _, _ = make_test_plant()
    H = hand_frame(plant)
    A = box.body_frame()
    with pytest.raises(ValueError, match="RelativePosition.name: expected a non-empty string"):
        RelativePosition(plant, name="", frame_A=A, frame_B=H)
    with pytest.raises(ValueError, match="RelativePosition.frame_B: .* does not belong"):
        RelativePosition(plant, name="p", frame_A=A, frame_B=hand_frame(other))
    with pytest.raises(ValueError, match="RelativePosition.frame_A: expected a pydrake Frame"):
        RelativePosition(plant, name="p", frame_A="box", frame_B=H)
    with pytest.raises(ValueError, match="RelativePosition.p_BQ_B: expected 3 finite numbers"):
        RelativePosition(plant, name="p", frame_A=A, frame_B=H, p_BQ_B=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="RelativeOrientation.frame_A: .* does not belong"):
        RelativeOrientation(plant, name="r", frame_A=other.world_frame(), frame_B=H)
    with pytest.raises(ValueError, match="JointPositions.joints: expected at least one joint"):
        JointPositions(plant, name="j", joints=[])
    with pytest.raises(ValueError, match="JointPositions.joints: expected single-DoF joints"):
        JointPositions(plant, name="j", joints=[plant.GetJointByName("box")])
    with pytest.raises(ValueError, match="JointPositions.joints: expected distinct joints"):
        JointPositions(plant, name="j", joints=[plant.GetJointByName("j1")] * 2)
    with pytest.raises(ValueError, match="JointPositions.joints: expected joints of the plant"):
        JointPositions(plant, name="j", joints=[other.GetJointByName("j1")])
    with pytest.raises(ValueError, match="HeightAboveTable.body: expected a body of the plant"):
        HeightAboveTable(plant, name="h", body=other.GetBodyByName("box"), table_top_height=0)
    with pytest.raises(ValueError, match="HeightAboveTable.table_top_height: expected a finite"):
        HeightAboveTable(plant, name="h", body=box, table_top_height=np.inf)
    with pytest.raises(ValueError, match="HeightAboveTable.p_BQ_B: expected a non-empty list"):
        HeightAboveTable(plant, name="h", body=box, table_top_height=0.0, p_BQ_B=[[0.0, 0.0]])
    with pytest.raises(ValueError, match="TaskCoordinateSystem.coordinate: expected a Task"):
        TaskCoordinateSystem(plant, "xyz")
    unfinalized = type(plant)(0.0)
    with pytest.raises(ValueError, match="RelativePosition.plant: expected a finalized"):
        RelativePosition(unfinalized, name="p", frame_A=A, frame_B=H)


def _heading_coordinates(plant, box):
    box_frame = box.body_frame()
    H = hand_frame(plant)
    return [
        PositionInHeadingFrame(plant, name="above_top", frame_A=box_frame, frame_B=H,
                               p_BQ_B=[0.01, 0.0, 0.05], p_AP_A=BOX_CORNERS),
        PositionInHeadingFrame(plant, name="world_axes", frame_A=box_frame, frame_B=H,
                               axes="world"),
        HeightAboveSurface(plant, name="height", frame_S=box_frame, frame_B=H),
    ]


def _box_at_rest(plant, x, box):
    """x with the box's velocity zero (Jdot v of the heading coordinates is exact then)."""
    x = x.copy()
    start = plant.num_positions() + box.floating_velocities_start_in_v()
    x[start : start + 6] = 0.0
    return x


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_heading_coordinates_match_finite_differences(seed):
    """ydot = J v for any motion of the robot and the object; J vdot + Jdot v while the object
    is at rest (it does not accelerate either)."""
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    x_moving = random_state(plant, rng)
    nq = plant.num_positions()
    vdot = rng.normal(size=plant.num_velocities())
    for coordinate in _heading_coordinates(plant, box):
        y0, context0 = _y_at(plant, coordinate, x_moving, vdot, 0.0)
        J = coordinate.CalcJacobian(plant, context0)
        h1 = 1e-5
        ydot_fd = (
            _y_at(plant, coordinate, x_moving, vdot, h1)[0]
            - _y_at(plant, coordinate, x_moving, vdot, -h1)[0]
        ) / (2 * h1)
        np.testing.assert_allclose(J @ x_moving[nq:], ydot_fd, rtol=1e-5, atol=1e-6)
    x_rest = _box_at_rest(plant, x_moving, box)
    vdot_rest = _box_at_rest(plant, np.concatenate([np.zeros(nq), vdot]), box)[nq:]
    for coordinate in _heading_coordinates(plant, box):
        y0, context0 = _y_at(plant, coordinate, x_rest, vdot_rest, 0.0)
        J = coordinate.CalcJacobian(plant, context0)
        bias = coordinate.CalcBias(plant, context0)
        h2 = 2e-3
        y_p, _ = _y_at(plant, coordinate, x_rest, vdot_rest, h2)
        y_m, _ = _y_at(plant, coordinate, x_rest, vdot_rest, -h2)
        np.testing.assert_allclose(
            J @ vdot_rest + bias, (y_p - 2 * y0 + y_m) / h2**2, rtol=1e-4, atol=1e-4
        )


def test_heading_frame_keeps_above_and_in_front_when_the_object_tips():
    """The hand 10 cm above the object's top: y is (0, 0, 0.1) whether the box stands on its
    end or lies on either face, turned by any heading."""
    plant, _, box = make_test_plant()
    H = hand_frame(plant)
    coordinate = PositionInHeadingFrame(
        plant, name="above_top", frame_A=box.body_frame(), frame_B=H, p_AP_A=BOX_CORNERS
    )
    context = plant.CreateDefaultContext()
    p_WH = H.CalcPoseInWorld(context).translation()
    for rpy, top in (([0, 0, 0.3], 0.11), ([np.pi / 2, 0, -0.4], 0.075),
                     ([-np.pi / 2, 0, 0.2], 0.075)):
        p_WB = p_WH - np.array([0.0, 0.0, top + 0.1])
        plant.SetFreeBodyPose(context, box, RigidTransform(RollPitchYaw(rpy), p_WB))
        np.testing.assert_allclose(coordinate.CalcY(plant, context), [0, 0, 0.1], atol=1e-12)
    # In front of the object along its heading: the box turned by yaw 0.3 about the world z.
    plant.SetFreeBodyPose(context, box, RigidTransform(RollPitchYaw(0, 0, 0.3), [0, 0, 0]))
    p_WH = H.CalcPoseInWorld(context).translation()
    c, s = np.cos(0.3), np.sin(0.3)
    expected = np.array([c * p_WH[0] + s * p_WH[1], -s * p_WH[0] + c * p_WH[1], p_WH[2] - 0.11])
    np.testing.assert_allclose(coordinate.CalcY(plant, context), expected, atol=1e-12)


def test_heading_frame_of_an_object_on_the_face_its_x_axis_points_through():
    """A box standing on the face its x axis points through (a book on its spine) has no
    heading of x; its heading frame then takes the heading of its y axis less 90 deg, which
    is the heading x had before the box turned up: the box at yaw 0.3 gives the same
    horizontal coordinates lying on its base and standing on its x face. J stays exact."""
    plant, _, box = make_test_plant()
    H = hand_frame(plant)
    coordinate = PositionInHeadingFrame(
        plant, name="p", frame_A=box.body_frame(), frame_B=H, p_AP_A=BOX_CORNERS
    )
    context = plant.CreateDefaultContext()
    y = {}
    for name, pitch in (("base", 0.0), ("x face", -np.pi / 2), ("near x face", -1.45)):
        plant.SetFreeBodyPose(
            context, box, RigidTransform(RollPitchYaw(0.0, pitch, 0.3), [0.05, -0.02, 0.0])
        )
        y[name] = coordinate.CalcY(plant, context)
        assert np.all(np.isfinite(y[name])), name
    np.testing.assert_allclose(y["x face"][:2], y["base"][:2], atol=1e-12)
    np.testing.assert_allclose(y["near x face"][:2], y["base"][:2], atol=1e-12)
    # On the x face, any motion: ydot = J v.
    rng = np.random.default_rng(5)
    x = random_state(plant, rng)
    nq = plant.num_positions()
    start = box.floating_positions_start()
    # Tilted a little, so that one corner is the highest (the origin switches at ties).
    x[start:start + 4] = RollPitchYaw(0.05, -np.pi / 2 + 0.03, 0.3).ToQuaternion().wxyz()
    vdot = rng.normal(size=plant.num_velocities())
    _, context0 = _y_at(plant, coordinate, x, vdot, 0.0)
    J = coordinate.CalcJacobian(plant, context0)
    h = 1e-5
    ydot_fd = (_y_at(plant, coordinate, x, vdot, h)[0]
               - _y_at(plant, coordinate, x, vdot, -h)[0]) / (2 * h)
    np.testing.assert_allclose(J @ x[nq:], ydot_fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("seed", [13, 14])
def test_heading_orientation_matches_finite_differences(seed):
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    x0 = random_state(plant, rng)
    nq = plant.num_positions()
    vdot = rng.normal(size=plant.num_velocities())
    R_AhR = RotationMatrix(RollPitchYaw(0.4, -0.2, 1.0))
    coordinate = OrientationInHeadingFrame(
        plant, name="o", frame_A=box.body_frame(), frame_B=hand_frame(plant), R_AhR=R_AhR
    )
    y0, context0 = _y_at(plant, coordinate, x0, vdot, 0.0)
    # y against R_RH from the world poses and the heading built by hand.
    x_W = plant.EvalBodyPoseInWorld(context0, box).rotation().matrix()[:, 0]
    R_WAh = RotationMatrix.MakeZRotation(np.arctan2(x_W[1], x_W[0]))
    R_WH = hand_frame(plant).CalcRotationMatrixInWorld(context0)
    R_RH = R_AhR.inverse() @ R_WAh.inverse() @ R_WH
    np.testing.assert_allclose(
        RotationMatrix(Quaternion(y0)).matrix(), R_RH.matrix(), rtol=0, atol=1e-12
    )
    J = coordinate.CalcJacobian(plant, context0)
    w_fd = _angular_velocity_fd(plant, coordinate, x0, vdot, 0.0, 1e-5)
    np.testing.assert_allclose(J @ x0[nq:], w_fd, rtol=1e-5, atol=1e-5)
    x_rest = _box_at_rest(plant, x0, box)
    vdot_rest = _box_at_rest(plant, np.concatenate([np.zeros(nq), vdot]), box)[nq:]
    _, context0 = _y_at(plant, coordinate, x_rest, vdot_rest, 0.0)
    J = coordinate.CalcJacobian(plant, context0)
    bias = coordinate.CalcBias(plant, context0)
    h2 = 1e-3
    alpha_fd = (
        _angular_velocity_fd(plant, coordinate, x_rest, vdot_rest, h2, 1e-5)
        - _angular_velocity_fd(plant, coordinate, x_rest, vdot_rest, -h2, 1e-5)
    ) / (2 * h2)
    np.testing.assert_allclose(J @ vdot_rest + bias, alpha_fd, rtol=1e-4, atol=1e-4)


def _across(plant, box, kind="position"):
    world = plant.world_frame()
    if kind == "position":
        return PositionInHeadingFrame(
            plant, name="across", frame_A=box.body_frame(), frame_B=hand_frame(plant),
            axes="across", p_AP_A=BOX_CORNERS, frame_F=world,
        )
    return OrientationInHeadingFrame(
        plant, name="across_o", frame_A=box.body_frame(), frame_B=hand_frame(plant),
        R_AhR=RotationMatrix(RollPitchYaw(0.3, 0.2, -0.5)), axes="across",
        p_AP_A=BOX_CORNERS, frame_F=world,
    )


def test_across_axes_run_across_the_narrowest_horizontal_extent_towards_the_facing_frame():
    """The box spans 0.04 (x), 0.15 (y), 0.22 (z). Standing on z: x is the narrow horizontal
    axis; lying on x: y is. The frame's y axis turns towards the world origin either way."""
    plant, _, box = make_test_plant()
    coordinate = _across(plant, box)
    context = plant.CreateDefaultContext()
    H = hand_frame(plant)
    for rpy, p_WB, x_expected in (
        ([0, 0, 0.2], [0.8, -0.4, 0.3], RotationMatrix.MakeZRotation(0.2).matrix()[:, 0]),
        ([0, np.pi / 2, 0.1], [0.8, -0.4, 0.3], None),
    ):
        plant.SetFreeBodyPose(context, box, RigidTransform(RollPitchYaw(rpy), p_WB))
        R_WB = RotationMatrix(RollPitchYaw(rpy)).matrix()
        if x_expected is None:
            x_expected = R_WB[:, 1]  # lying on its x face: y is the narrow horizontal axis.
        # Its sign: e_z x x points towards the world origin from the box.
        if np.cross([0, 0, 1], x_expected) @ -np.asarray(p_WB) < 0:
            x_expected = -np.asarray(x_expected)
        top = max((R_WB @ np.array(c))[2] for c in BOX_CORNERS)
        p_WO = np.asarray(p_WB) + [0, 0, top]
        R_WAh = RotationMatrix.MakeZRotation(np.arctan2(x_expected[1], x_expected[0]))
        expected = R_WAh.inverse() @ (H.CalcPoseInWorld(context).translation() - p_WO)
        np.testing.assert_allclose(coordinate.CalcY(plant, context), expected, atol=1e-12)


@pytest.mark.parametrize("seed", [15, 16])
def test_across_coordinates_match_finite_differences(seed):
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    x0 = random_state(plant, rng)
    nq = plant.num_positions()
    vdot = rng.normal(size=plant.num_velocities())
    position = _across(plant, box)
    y0, context0 = _y_at(plant, position, x0, vdot, 0.0)
    h = 1e-5
    ydot_fd = (_y_at(plant, position, x0, vdot, h)[0] - _y_at(plant, position, x0, vdot, -h)[0])
    np.testing.assert_allclose(
        position.CalcJacobian(plant, context0) @ x0[nq:], ydot_fd / (2 * h), rtol=1e-5, atol=1e-6
    )
    orientation = _across(plant, box, "orientation")
    _, context0 = _y_at(plant, orientation, x0, vdot, 0.0)
    w_fd = _angular_velocity_fd(plant, orientation, x0, vdot, 0.0, 1e-5)
    np.testing.assert_allclose(
        orientation.CalcJacobian(plant, context0) @ x0[nq:], w_fd, rtol=1e-5, atol=1e-5
    )


@pytest.mark.parametrize("seed", [20, 21])
def test_task_kinematics_gives_each_coordinate_as_evaluated_alone(seed):
    """TaskKinematics (one kernel call for all coordinates, on the frames they share) gives
    every coordinate's y, ydot, J and Jdot v as its own CalcAll does, for every kind."""
    plant, _, box = make_test_plant()
    rng = np.random.default_rng(seed)
    x = random_state(plant, rng)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    H = hand_frame(plant)
    coordinates = [
        *_coordinates(plant, box), *_heading_coordinates(plant, box),
        _across(plant, box), _across(plant, box, "orientation"),
        *(OrientationInReference(plant, name=f"ref{k}", frame_A=box.body_frame(), frame_B=H,
                                 R_AR=RotationMatrix(RollPitchYaw(0.1 * k, -0.2, 0.3 * k)))
          for k in range(2)),
    ]
    kinematics = TaskKinematics(plant, coordinates)
    kinematics_context = kinematics.CreateDefaultContext()
    kinematics.get_plant_state_input_port().FixValue(kinematics_context, x)
    states = kinematics.get_task_states_output_port().Eval(kinematics_context)
    J_all, bias_all = kinematics.get_jacobians_output_port().Eval(kinematics_context)
    nq = plant.num_positions()
    for coordinate in coordinates:
        k = kinematics.coordinate_index(coordinate.name)
        y, J, bias = coordinate.CalcAll(plant, context)
        block = states[kinematics.task_state_slice(k)]
        np.testing.assert_allclose(block[: coordinate.num_y], y, rtol=0, atol=1e-14)
        np.testing.assert_allclose(block[coordinate.num_y :], J @ x[nq:], rtol=0, atol=1e-12)
        np.testing.assert_allclose(J_all[kinematics.rows(k)], J, rtol=0, atol=1e-13)
        np.testing.assert_allclose(bias_all[kinematics.rows(k)], bias, rtol=0, atol=1e-13)
