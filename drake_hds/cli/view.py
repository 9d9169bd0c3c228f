"""``drake-hds view [SCENE] [--html FILE]``: the scene in Meshcat, optionally as a static HTML."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role, StartMeshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_hds.errors import InputError
from drake_hds.robot import (
    SCENES,
    add_frontal_grasp_demo,
    add_joint_pd_controller,
    add_robot_scene,
    set_default_robot_configuration,
)


def add_parser(subparsers) -> None:
    """Declares ``drake-hds view`` in ``subparsers``."""
    parser = subparsers.add_parser(
        "view", help="Show a robot scene in Meshcat; --html FILE writes a static HTML of it.",
        description="Builds a scene (a name of drake_hds.robot's scenes or a *.dmd.yaml file) "
        "in its default pose and shows it in Meshcat (the URL is printed), or with --html "
        "writes a static HTML page of it that a browser opens without a server.",
    )
    add_view_arguments(parser)
    parser.set_defaults(func=run_view)



def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the arguments of ``drake-hds view``."""
    parser.add_argument(
        "scene",
        nargs="?",
        default=None,
        metavar="SCENE",
        help=f"one of {', '.join(SCENES)}, one of those + _hydroelastic (the hand's pads "
        "compliant hydroelastic) or a *.dmd.yaml file (default: the undisturbed scenario's)",
    )
    parser.add_argument("--html", metavar="FILE", help="also write a static HTML of the scene")
    parser.add_argument(
        "--duration",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="simulate this long with the robot held at its nominal pose (default 0: static)",
    )
    parser.add_argument(
        "--demo",
        action="store_true",
        help="run the joint-space frontal grasp-and-lift of the scene's one object (the "
        "upright box of the default scene) instead of holding still "
        "(the duration defaults to the whole plan)",
    )
    parser.add_argument(
        "--collision", action="store_true", help="show collision geometry instead of visuals"
    )


def run_view(args: argparse.Namespace) -> int:
    """Runs ``drake-hds view``; returns the exit code.

    Raises:
        InputError: bad scene, negative duration, or an HTML path whose directory is missing.
    """
    if not np.isfinite(args.duration) or args.duration < 0.0:
        raise InputError(f"--duration: expected a time >= 0 s, got {args.duration}")
    html = Path(args.html) if args.html else None
    if html is not None and not html.parent.is_dir():
        raise InputError(f"--html: {html}: directory {html.parent} does not exist")
    builder = DiagramBuilder()
    from drake_hds.scenario import default_scene

    scene = add_robot_scene(builder, scene=args.scene or default_scene())
    set_default_robot_configuration(scene)
    duration = args.duration
    if args.demo:
        _, times = add_frontal_grasp_demo(builder, scene=scene)
        duration = duration if duration > 0.0 else times["end"]
    else:
        controller = add_joint_pd_controller(builder, scene=scene)
        hold = builder.AddSystem(
            ConstantVectorSource(np.r_[scene.nominal_q_arm, scene.nominal_q_hand])
        )
        hold.set_name("nominal_configuration")
        builder.Connect(hold.get_output_port(), controller.get_desired_position_input_port())
    try:
        meshcat = StartMeshcat()
    except Exception as e:  # noqa: BLE001 - any failure to open the server is reported alike
        detail = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"drake-hds: error: view: cannot start a Meshcat server: {detail}", file=sys.stderr)
        return 1
    role = Role.kProximity if args.collision else Role.kIllustration
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, scene.scene_graph, meshcat, MeshcatVisualizerParams(role=role)
    )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    if duration > 0.0:
        visualizer.StartRecording()
        simulator.AdvanceTo(duration)
        visualizer.StopRecording()
        visualizer.PublishRecording()
    else:
        simulator.Initialize()
        diagram.ForcedPublish(simulator.get_context())
    print(f"drake-hds: view: {scene.scene_file.name} at {meshcat.web_url()}")
    if html is not None:
        html.write_text(meshcat.StaticHtml())
        print(f"drake-hds: view: wrote {html}")
    elif sys.stdin.isatty():
        input("Press Enter to quit.")
    return 0
