"""Cost of one TaskSpaceInverseDynamics evaluation against one plant time step, and the
largest torque jump per 1e-3 of activation for the two blending laws.

Scene: the WAM + BarrettHand with the upright book (discrete SAP plant, 1 ms, contact on).
The controller has a hand-position task (book frame, 3 rows) and a finger task (3 rows),
both active. Figures (median over repeats of the mean over N evaluations, microseconds):

- controller: evaluate the ``actuation`` output after changing the plant state input (so
  the cache recomputes);
- plant step: one 1 ms step of the plant alone in a Simulator (actuation fixed; SAP solve
  with contact queries and the hand's coupler constraints);
- ratio controller / plant step, measured in the same run.

Blending: the swept task's activation goes 0 -> 1 in steps of 1e-3 at a fixed state; printed
is max_k |T(a_k+1) - T(a_k)|_inf / |T(1) - T(0)|_inf for ``rcs`` and ``paper``.

    python3 benchmarks/bench_controller.py [--n 300] [--repeats 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_hds.control import TaskSpaceControllerConfig, TaskSpaceInverseDynamics
from drake_hds.primitives.task_coordinates import JointPositions, RelativePosition
from drake_hds.robot import HAND_COUPLINGS, add_robot_scene, set_robot_configuration


def _controller(scene, blending="rcs"):
    plant = scene.plant
    tasks = [
        RelativePosition(
            plant,
            name="xyz_hand_book",
            frame_A=scene.objects["book"].body_frame(),
            frame_B=scene.hand_frame,
        ),
        JointPositions(plant, name="fingers", joints=scene.hand_actuated_joints[1:]),
    ]
    couplings = [
        (plant.GetJointByName(f, scene.hand), plant.GetJointByName(leader, scene.hand), r)
        for f, (leader, r) in HAND_COUPLINGS.items()
    ]
    return TaskSpaceInverseDynamics(
        plant,
        arm_joints=scene.arm_joints,
        hand_joints=scene.hand_actuated_joints,
        couplings=couplings,
        tasks=tasks,
        config=TaskSpaceControllerConfig(blending=blending),
    )


def _median_mean_us(fn, n, repeats):
    means = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(n):
            fn(i)
        means.append((time.perf_counter() - t0) / n * 1e6)
    return float(np.median(means))


def _blending_jump(scene, plant_context, blending):
    controller = _controller(scene, blending)
    context = controller.CreateDefaultContext()
    controller.get_plant_state_input_port().FixValue(
        context, scene.plant.GetPositionsAndVelocities(plant_context)
    )
    controller.get_task_command_input_port("xyz_hand_book").FixValue(context, [0.1, 0.0, 0.05])
    controller.get_task_command_input_port("fingers").FixValue(context, np.zeros(3))
    controller.get_activation_input_port("fingers").FixValue(context, [1.0])
    torques = []
    for a in np.linspace(0.0, 1.0, 1001):
        controller.get_activation_input_port("xyz_hand_book").FixValue(context, [a])
        u = controller.get_actuation_output_port().Eval(context)
        s = controller.get_saturation_output_port().Eval(context)
        torques.append(u + s)
    T = np.array(torques)
    return float(np.abs(np.diff(T, axis=0)).max() / np.abs(T[-1] - T[0]).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    plant = scene.plant
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(root)
    set_robot_configuration(scene, pc, q_hand=np.array([0.0, 0.5, 0.5, 0.5]))
    x0 = plant.GetPositionsAndVelocities(pc)
    rng = np.random.default_rng(0)
    wiggle = rng.normal(size=(args.n, x0.size)) * 1e-6

    controller = _controller(scene)
    cc = controller.CreateDefaultContext()
    controller.get_plant_state_input_port().FixValue(cc, x0)
    controller.get_task_command_input_port("xyz_hand_book").FixValue(cc, [0.1, 0.0, 0.05])
    controller.get_task_command_input_port("fingers").FixValue(cc, [0.3, 0.3, 0.3])
    controller.get_activation_input_port("xyz_hand_book").FixValue(cc, [1.0])
    controller.get_activation_input_port("fingers").FixValue(cc, [0.7])
    u0 = controller.get_actuation_output_port().Eval(cc).copy()

    def controller_eval(i):
        controller.get_plant_state_input_port().FixValue(cc, x0 + wiggle[i])
        controller.get_actuation_output_port().Eval(cc)

    plant.get_actuation_input_port().FixValue(pc, u0)
    simulator = Simulator(diagram, root)
    simulator.Initialize()
    dt = plant.time_step()

    def plant_steps():
        # One repeat: n plant steps (SAP solve, contact and coupler constraints) from x0.
        plant.SetPositionsAndVelocities(pc, x0)
        t0 = time.perf_counter()
        simulator.AdvanceTo(root.get_time() + args.n * dt)
        return (time.perf_counter() - t0) / args.n * 1e6

    controller_us = _median_mean_us(controller_eval, args.n, args.repeats)
    step_us = float(np.median([plant_steps() for _ in range(args.repeats)]))
    figures = {
        "controller_eval_us": controller_us,
        "plant_step_us": step_us,
        "controller_over_plant_step": controller_us / step_us,
        "time_step_s": plant.time_step(),
        "max_jump_per_1e-3_activation_rcs": _blending_jump(scene, pc, "rcs"),
        "max_jump_per_1e-3_activation_paper": _blending_jump(scene, pc, "paper"),
    }
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for key, value in figures.items():
            print(f"{key:40s} {value:.4g}")


if __name__ == "__main__":
    main()
