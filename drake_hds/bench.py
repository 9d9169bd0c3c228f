"""``drake-hds bench``: the cost of the skill hierarchy against the plant alone, in one run.

Both runs use the same scenario (scene, start state, plant and simulator configs) and the same
simulated duration:

- **plant alone**: the scene with a trivial controller, the start configuration's gravity
  torque held constant (no Python system in the loop);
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

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_hds.robot import JointPdController, add_robot_scene
from drake_hds.scenario import Scenario, build_scenario_diagram, initialize_context, simulate


def _plant_alone_wall_time(scenario: Scenario, duration: float) -> float:
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scenario.scene, plant_config=scenario.plant_config)
    source = builder.AddNamedSystem("gravity_torque", ConstantVectorSource([0.0] * 11))
    builder.Connect(source.get_output_port(), scene.plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    initialize_context(scenario, scene, context)
    plant_context = scene.plant.GetMyContextFromRoot(context)
    # The trivial controller: the gravity torque of the start configuration, held constant.
    pd = JointPdController(scene=scene)
    pd_context = pd.CreateDefaultContext()
    pd.get_estimated_state_input_port().FixValue(
        pd_context, scene.plant.GetPositionsAndVelocities(plant_context)
    )
    pd.get_desired_position_input_port().FixValue(
        pd_context, scene.plant.GetPositions(plant_context)[scene.actuated_position_indices]
    )
    source.get_mutable_source_value(source.GetMyMutableContextFromRoot(context)).SetFromVector(
        pd.get_actuation_output_port().Eval(pd_context)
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


