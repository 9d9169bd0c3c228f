"""A minimal run of a skill hierarchy on a robot scene: scene, hierarchy, step, loggers.

This is the smallest complete use of :func:`~drake_hds.skills.builder.add_skill_hierarchy`:
the scene's plant, the hierarchy, a step of the root skill's activation from 0 to 1 at
``activation_time`` (the only time-based input) and a log of every activation and of the
book's pose. Scenarios with disturbances, figures and summaries build on the same calls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from drake_hds.control import TaskSpaceControllerConfig
from drake_hds.robot import add_robot_scene, set_robot_configuration
from drake_hds.skills.builder import SkillHierarchy, add_skill_hierarchy
from drake_hds.skills.spec import SkillSpec


def default_simulator_config() -> SimulatorConfig:
    """Explicit Euler at the plant's 1 ms step, without error control.

    The continuous states (MP predictions with T_p >= 0.05 s, AD potentials with tau >= 0.1 s)
    change little within 1 ms (dt / T_p <= 0.02, far inside explicit Euler's stability limit
    of 2), and their inputs from the discrete plant change only at its 1 ms updates; one
    derivative evaluation per step halves the Python cost of a second-order scheme.
    """
    return SimulatorConfig(
        integration_scheme="explicit_euler", max_step_size=1e-3, use_error_control=False
    )


def activation_step(activation_time: float) -> PiecewisePolynomial:
    """a(t) = 0 for t < activation_time, 1 from then on (zero-order hold, held beyond its end)."""
    if activation_time <= 0.0:
        return PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], [[1.0, 1.0]])
    t = activation_time
    return PiecewisePolynomial.ZeroOrderHold([0.0, t, t + 1.0], [[0.0, 1.0, 1.0]])


def build_grasp_diagram(
    *,
    spec: SkillSpec,
    scene_name: str = "book_upright",
    activation_time: float = 0.5,
    log_period: float = 0.01,
    controller_config: TaskSpaceControllerConfig | None = None,
) -> tuple[Diagram, SkillHierarchy]:
    """Scene + hierarchy + root step + loggers, built into one diagram.

    Loggers (VectorLogSink, ``log_period`` s): ``"log.<name>.activation"`` for every
    primitive and skill other than the root, ``"log.<name>.goal_distance"`` for every child,
    ``"log.<name>.responsibility"`` and ``"log.<name>.prediction_error"`` likewise,
    ``"log.<skill>.stimulus_terms"`` and ``"log.<skill>.potential"`` for every skill,
    ``"log.root.activation"`` for the step, ``"log.plant_state"`` and
    ``"log.controller.saturation"``.
    """
    if not activation_time >= 0.0:
        raise ValueError(f"activation_time: expected a time >= 0 s, got {activation_time}")
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scene_name)
    hierarchy = add_skill_hierarchy(
        builder, spec=spec, scene=scene, controller_config=controller_config
    )
    step = builder.AddSystem(TrajectorySource(activation_step(activation_time)))
    step.set_name(f"{spec.root}.activation_step")
    builder.Connect(step.get_output_port(), hierarchy.root_activation_input)

    def log(name: str, port) -> None:
        sink = builder.AddSystem(VectorLogSink(port.size(), publish_period=log_period))
        sink.set_name(f"log.{name}")
        builder.Connect(port, sink.get_input_port())

    log("root.activation", step.get_output_port())
    for name, port in hierarchy.activation.items():
        log(f"{name}.activation", port)
    for name, (g, _, _) in hierarchy.signals.items():
        log(f"{name}.goal_distance", g)
    for name, ad in hierarchy.activation_dynamics.items():
        log(f"{name}.stimulus_terms", ad.GetOutputPort("stimulus_terms"))
        log(f"{name}.potential", ad.GetOutputPort("potential"))
    for name, (_, r, p) in hierarchy.signals.items():
        log(f"{name}.responsibility", r)
        log(f"{name}.prediction_error", p)
    log("plant_state", scene.plant.get_state_output_port())
    log("controller.saturation", hierarchy.controller.get_saturation_output_port())
    return builder.Build(), hierarchy


@dataclass
class GraspRun:
    """A finished run: the simulator and readers of its logs."""

    diagram: Diagram
    hierarchy: SkillHierarchy
    simulator: Simulator

    def log(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(times (T,), values (size, T)) of the logger ``"log.<name>"``."""
        sink = self.diagram.GetSubsystemByName(f"log.{name}")
        data = sink.FindLog(self.simulator.get_context())
        return data.sample_times(), data.data()


def run_grasp(
    diagram: Diagram,
    hierarchy: SkillHierarchy,
    *,
    duration: float,
    q_arm: np.ndarray | None = None,
    q_hand: np.ndarray | None = None,
    simulator_config: SimulatorConfig | None = None,
) -> GraspRun:
    """Simulates ``diagram`` for ``duration`` s from the robot configuration (q_arm, q_hand)
    (default: the scene's nominal one), set with set_robot_configuration."""
    simulator = Simulator(diagram)
    ApplySimulatorConfig(simulator_config or default_simulator_config(), simulator)
    context = simulator.get_mutable_context()
    scene = hierarchy.scene
    set_robot_configuration(
        scene, scene.plant.GetMyMutableContextFromRoot(context), q_arm=q_arm, q_hand=q_hand
    )
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return GraspRun(diagram=diagram, hierarchy=hierarchy, simulator=simulator)
