"""Real-time factor of the plant alone: the upright-book scene with the joint PD grasp controller.

Scene: WAM + BarrettHand + table + book (discrete SAP, 1 ms, hydroelastic with point fallback,
four coupler constraints); the JointPdController (a Python LeafSystem, gravity compensation
through an internal plant context) follows ``frontal_grasp_plan``.  The first 3 simulated
seconds cover the approach, the closing of the fingers on the book (contact on) and the start
of the lift.  Printed: wall time and real-time factor (simulated / wall seconds), the best and
the median of the repeats; for reference, measured in the same run, the plant with its actuation
fixed to the nominal pose's gravity torque (no Python in the loop, the hand not touching the
book) over the same time.

    python3 benchmarks/bench_plant.py [--seconds 3] [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_hds.robot import (
    JointPdController,
    add_frontal_grasp_demo,
    add_robot_scene,
    set_default_robot_configuration,
)


def _run_grasp(seconds: float) -> float:
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    set_default_robot_configuration(scene)
    add_frontal_grasp_demo(builder, scene=scene)
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return time.perf_counter() - start


def _run_fixed_actuation(seconds: float) -> float:
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    set_default_robot_configuration(scene)
    # The gravity-compensating torque of the nominal pose, held constant.
    controller = JointPdController(scene=scene)
    context = controller.CreateDefaultContext()
    plant_context = scene.plant.CreateDefaultContext()
    controller.get_estimated_state_input_port().FixValue(
        context, scene.plant.GetPositionsAndVelocities(plant_context)
    )
    controller.get_desired_position_input_port().FixValue(
        context, np.r_[scene.nominal_q_arm, scene.nominal_q_hand]
    )
    u = controller.get_actuation_output_port().Eval(context)
    source = builder.AddSystem(ConstantVectorSource(u))
    builder.Connect(source.get_output_port(), scene.plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return time.perf_counter() - start


def main() -> None:
    """Runs the benchmark and prints the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    grasp = [_run_grasp(args.seconds) for _ in range(args.repeats)]
    fixed = [_run_fixed_actuation(args.seconds) for _ in range(args.repeats)]
    figures = {
        "simulated_s": args.seconds,
        "grasp_pd_wall_s_median": float(np.median(grasp)),
        "grasp_pd_rtf_median": args.seconds / float(np.median(grasp)),
        "grasp_pd_rtf_best": args.seconds / min(grasp),
        "fixed_actuation_wall_s_median": float(np.median(fixed)),
        "fixed_actuation_rtf_median": args.seconds / float(np.median(fixed)),
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"plant alone, {args.seconds:g} s simulated, {args.repeats} repeats")
    print(
        f"  scene + grasp PD controller: wall {figures['grasp_pd_wall_s_median']:.2f} s, "
        f"real-time factor {figures['grasp_pd_rtf_median']:.2f} "
        f"(best {figures['grasp_pd_rtf_best']:.2f})"
    )
    print(
        f"  scene, actuation fixed:      wall {figures['fixed_actuation_wall_s_median']:.2f} s, "
        f"real-time factor {figures['fixed_actuation_rtf_median']:.2f}"
    )


if __name__ == "__main__":
    main()
