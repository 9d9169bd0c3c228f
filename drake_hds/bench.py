"""``drake-hds bench``: the cost of the skill hierarchy against the plant alone, in one run.

Both runs use the same scenario (scene, start state, plant and simulator configs) and the same
simulated duration:

- **plant alone**: the scene with a trivial controller of Drake's C++ systems, a joint PD
  holding the start configuration plus its gravity torque (no Python system in the loop);
- **hierarchy**: the scenario's whole diagram (task coordinates, MPs, activation dynamics,
  controller), with no loggers and no visualizer.

The figures are real-time factors (simulated / wall seconds) and their ratio, measured back
to back, so that machine load affects both alike. ``profile`` gives the functions where the
hierarchy run spends its time (cProfile, by own time).
"""

from __future__ import annotations

import cProfile
import dataclasses
import io
import pstats
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource

from drake_hds.robot import JointPdController, JointPdGains, add_robot_scene
from drake_hds.scenario import Scenario, build_scenario_diagram, initialize_context, simulate


def _plant_alone_wall_time(scenario: Scenario, duration: float) -> float:
    """The scene under a trivial controller made of Drake's C++ systems only: a joint PD
    (PidController, no integral) holding the start configuration, plus the start
    configuration's gravity torque held constant, on the 11 actuators."""
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scenario.scene, plant_config=scenario.plant_config)
    plant = scene.plant
    gains = JointPdGains()
    P_x = np.zeros((22, plant.num_multibody_states()))
    for row, (q_index, v_index) in enumerate(
        zip(scene.actuated_position_indices, scene.actuated_velocity_indices, strict=True)
    ):
        P_x[row, q_index] = 1.0
        P_x[11 + row, plant.num_positions() + v_index] = 1.0
    pd = builder.AddNamedSystem(
        "joint_pd", PidController(P_x, np.array(gains.kp), np.zeros(11), np.array(gains.kd))
    )
    desired = builder.AddNamedSystem("desired_state", ConstantVectorSource(np.zeros(22)))
    gravity = builder.AddNamedSystem("gravity_torque", ConstantVectorSource(np.zeros(11)))
    adder = builder.AddNamedSystem("actuation", Adder(2, 11))
    builder.Connect(plant.get_state_output_port(), pd.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), pd.get_input_port_desired_state())
    builder.Connect(pd.get_output_port_control(), adder.get_input_port(0))
    builder.Connect(gravity.get_output_port(), adder.get_input_port(1))
    builder.Connect(adder.get_output_port(), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    initialize_context(scenario, scene, context)
    plant_context = plant.GetMyContextFromRoot(context)
    q_start = plant.GetPositions(plant_context)[scene.actuated_position_indices]
    desired.get_mutable_source_value(desired.GetMyMutableContextFromRoot(context)).SetFromVector(
        np.r_[q_start, np.zeros(11)]
    )
    # The gravity torque of the start configuration (through the hand's couplings), once.
    gravity_pd = JointPdController(scene=scene)
    gravity_context = gravity_pd.CreateDefaultContext()
    gravity_pd.get_estimated_state_input_port().FixValue(
        gravity_context, plant.GetPositionsAndVelocities(plant_context)
    )
    gravity_pd.get_desired_position_input_port().FixValue(gravity_context, q_start)
    gravity.get_mutable_source_value(gravity.GetMyMutableContextFromRoot(context)).SetFromVector(
        gravity_pd.get_actuation_output_port().Eval(gravity_context)
    )
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


def run_bench(scenario: Scenario, *, duration: float | None = None, profile: int = 0) -> dict:
    """Measures the plant alone and the full hierarchy on ``scenario``; returns the figures."""
    duration = scenario.duration if duration is None else duration
    plant_wall = _plant_alone_wall_time(scenario, duration)
    built = build_scenario_diagram(
        dataclasses.replace(scenario, duration=duration), meshcat=None, log_signals=False
    )
    profiler = cProfile.Profile() if profile else None
    if profiler:
        profiler.enable()
    _, hierarchy_wall, error = simulate(built)
    if profiler:
        profiler.disable()
    if error is not None:
        raise error
    figures = {
        "scenario": scenario.name,
        "sim_time": duration,
        "plant_alone": {"wall_time": plant_wall, "real_time_factor": duration / plant_wall},
        "hierarchy": {"wall_time": hierarchy_wall, "real_time_factor": duration / hierarchy_wall},
        "cost_ratio": hierarchy_wall / plant_wall,
        "num_python_systems": sum(
            1 for s in built.diagram.GetSystems() if type(s).__module__.startswith("drake_hds")
        ),
    }
    if profiler:
        stream = io.StringIO()
        pstats.Stats(profiler, stream=stream).sort_stats("tottime").print_stats(profile)
        figures["profile"] = stream.getvalue()
    return figures


