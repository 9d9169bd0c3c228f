"""Acceptance on the WAM + BarrettHand: an XYZ Hand-Object attractor reaches the pre-grasp.

The MP drives the paper's Eq. 2 controller (drake_hds.control) on the discrete SAP plant of
drake_hds.robot, from FRONTAL_PRE_GRASP_Q_ARM (hand 25 cm in front of the upright book). The
book is a free body standing on the table; moving it mid-motion (a state reset of its pose)
changes the hand-object coordinate, and the MP follows it because the coordinate is relative.
"""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from drake_hds.control.task_space_inverse_dynamics import AddTaskSpaceController
from drake_hds.primitives import (
    LinearAttractorConfig,
    LinearAttractorPrimitive,
    PredictionConfig,
    connect_task_state,
)
from drake_hds.primitives.task_coordinates import RelativePosition, TaskCoordinateSystem
from drake_hds.robot import FRONTAL_PRE_GRASP_Q_ARM, add_robot_scene, set_robot_configuration

# The book's front (its spine, facing the robot) is on the book frame's -x side.
PRE_GRASP = [-0.10, 0.0, 0.0]


class WamReach:
    def __init__(self):
        builder = DiagramBuilder()
        self.scene = add_robot_scene(builder, scene="book_upright")
        plant = self.scene.plant
        self.coordinate = RelativePosition(
            plant,
            name="xyz_hand_object",
            frame_A=self.scene.objects["book"].body_frame(),
            frame_B=self.scene.hand_frame,
        )
        coordinate_system = builder.AddSystem(TaskCoordinateSystem(plant, self.coordinate))
        builder.Connect(
            plant.get_state_output_port(), coordinate_system.get_plant_state_input_port()
        )
        self.mp = builder.AddSystem(
            LinearAttractorPrimitive(
                LinearAttractorConfig(
                    name="pre_grasp",
                    goal=PRE_GRASP,
                    gain=2.0,
                    max_speed=0.15,
                    goal_range=0.5,
                    prediction=PredictionConfig(time_constant=0.05, error_scale=0.02),
                )
            )
        )
        connect_task_state(
            builder,
            y=coordinate_system.get_y_output_port(),
            ydot=coordinate_system.get_ydot_output_port(),
            primitive=self.mp,
        )
        activation = builder.AddSystem(ConstantVectorSource([1.0]))
        builder.Connect(activation.get_output_port(), self.mp.get_activation_input_port())
        AddTaskSpaceController(
            builder,
            plant=plant,
            arm_joints=self.scene.arm_joints,
            hand_joints=self.scene.hand_actuated_joints,
            tasks=[self.coordinate],
            task_commands={
                "xyz_hand_object": (
                    self.mp.get_task_command_output_port(),
                    self.mp.get_command_weight_output_port(),
                )
            },
        )
        self.logs = {}
        for name, port in [
            ("p", self.mp.get_prediction_error_output_port()),
            ("g", self.mp.get_goal_distance_output_port()),
        ]:
            self.logs[name] = builder.AddSystem(VectorLogSink(1, publish_period=0.005))
            builder.Connect(port, self.logs[name].get_input_port())
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        set_robot_configuration(self.scene, self.plant_context, q_arm=FRONTAL_PRE_GRASP_Q_ARM)
        self.simulator.Initialize()

    def p_OH_O(self):
        """Hand position in the book frame, from the world poses (not the task coordinate)."""
        X_WO = self.scene.objects["book"].body_frame().CalcPoseInWorld(self.plant_context)
        X_WH = self.scene.hand_frame.CalcPoseInWorld(self.plant_context)
        return X_WO.inverse().multiply(X_WH.translation())

    def book_pose(self):
        return self.scene.plant.GetFreeBodyPose(self.plant_context, self.scene.objects["book"])

    def log(self, name):
        data = self.logs[name].FindLog(self.context)
        return data.sample_times(), data.data()[0]


def test_wam_reaches_pre_grasp_from_the_frontal_pre_grasp_configuration():
    reach = WamReach()
    np.testing.assert_allclose(reach.p_OH_O(), [-0.25, 0.0, 0.0], atol=1e-3)
    reach.simulator.AdvanceTo(3.5)
    assert np.linalg.norm(reach.p_OH_O() - PRE_GRASP) < 0.01
    _, g = reach.log("g")
    assert g[-1] < 0.02 and np.all((g >= 0) & (g <= 1))


def test_wam_still_arrives_after_the_book_is_moved_mid_motion():
    reach = WamReach()
    reach.simulator.AdvanceTo(0.5)
    distance_before = np.linalg.norm(reach.p_OH_O() - PRE_GRASP)
    assert distance_before > 0.05  # mid-motion
    X_WO = reach.book_pose()
    delta = np.array([0.03, -0.04, 0.0])  # 5 cm along the table
    moved = RigidTransform(X_WO.rotation(), X_WO.translation() + delta)
    reach.scene.plant.SetFreeBodyPose(reach.plant_context, reach.scene.objects["book"], moved)
    t_reset = reach.context.get_time()
    reach.simulator.AdvanceTo(4.5)
    t, p = reach.log("p")
    assert np.max(p[(t > t_reset) & (t <= t_reset + 0.05)]) > 0.5
    assert np.max(p[t > t_reset + 1.5]) < 0.1
    # The hand arrives at the pre-grasp relative to the moved book, within 1 cm.
    assert np.linalg.norm(reach.p_OH_O() - PRE_GRASP) < 0.01
    # The book stayed where it was put (standing, not pushed by the hand).
    np.testing.assert_allclose(reach.book_pose().translation(), moved.translation(), atol=2e-3)
    np.testing.assert_allclose(
        reach.book_pose().rotation().matrix(), moved.rotation().matrix(), atol=1e-2
    )
    # And the arrival point in the world moved with the book.
    X_WH = reach.scene.hand_frame.CalcPoseInWorld(reach.plant_context)
    expected_W = moved.multiply(np.array(PRE_GRASP))
    assert np.linalg.norm(X_WH.translation() - expected_W) < 0.01


def test_mp_of_the_wrong_size_cannot_be_wired_to_the_hand_object_coordinate():
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    coordinate = RelativePosition(
        scene.plant, name="xyz", frame_A=scene.objects["book"].body_frame(),
        frame_B=scene.hand_frame
    )
    system = builder.AddSystem(TaskCoordinateSystem(scene.plant, coordinate))
    mp = builder.AddSystem(LinearAttractorPrimitive(LinearAttractorConfig(goal=[-0.1, 0.0])))
    with pytest.raises(ValueError, match="expects y and ydot of size 2, got y of size 3"):
        connect_task_state(
            builder, y=system.get_y_output_port(), ydot=system.get_ydot_output_port(), primitive=mp
        )
