"""Running a scenario: its start state (:func:`initialize_context`, set once per run), the
simulator (:func:`make_simulator`), the loop with its divergence check and ``stop_when`` rule
(:func:`simulate`), the undisturbed reference of ``reaction_time``
(:func:`reference_activations`), and :func:`run_scenario`, which writes a run's results.
"""

import dataclasses
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from drake_hds.disturbances import advance_with_changes
from drake_hds.errors import InputError, SimulationDivergedError
from drake_hds.outputs import metrics
from drake_hds.outputs.metrics import LEFT_TABLE_DEPTH, SUCCESS_FINGERS, SUCCESS_HEIGHT
from drake_hds.progress import ProgressBar
from drake_hds.robot import POSTURES, RobotScene, set_robot_configuration
from drake_hds.scenario.build import ScenarioDiagram, build_scenario_diagram
from drake_hds.scenario.config import STOP_CHECK_PERIOD, ObjectStart, Scenario
from drake_hds.scenario.figures import write_figures
from drake_hds.scenario.summary import collect_signals, fingers_touching, object_height, summarize


def initialize_context(scenario: Scenario, scene: RobotScene, context) -> None:
    """Sets the start state of ``scenario`` in a root context of a diagram that holds
    ``scene``: the robot configuration and the objects' poses (with their seeded random
    offsets, drawn in the scene's order of objects)."""
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)
    set_robot_configuration(
        scene, plant_context,
        q_arm=np.array(
            POSTURES[scenario.start_posture] if scenario.q_arm_start is None
            else scenario.q_arm_start
        ),
        q_hand=None if scenario.q_hand_start is None else np.array(scenario.q_hand_start),
    )
    for name in scenario.objects:
        scene.object_body(name, key=f"scenario {scenario.name!r}: objects.{name}")
    rng = np.random.default_rng(scenario.random_seed)
    for name, body in scene.objects.items():
        start = scenario.objects.get(name, ObjectStart())
        X_WB = scene.plant.GetFreeBodyPose(plant_context, body)
        p = X_WB.translation() if start.position is None else np.array(start.position)
        R = (X_WB.rotation() if start.rpy_deg is None
             else RollPitchYaw(np.radians(start.rpy_deg)).ToRotationMatrix())
        if start.position_noise > 0:
            p = p + np.array([*rng.normal(0.0, start.position_noise, 2), 0.0])
        scene.plant.SetFreeBodyPose(plant_context, body, RigidTransform(R, p))
    _check_objects_are_clear(scenario, scene, context)


#: How deep [m] an object may start in another body (it rests on the table at about 0).
START_PENETRATION_TOLERANCE = 1e-3


def _check_objects_are_clear(scenario: Scenario, scene: RobotScene, context) -> None:
    """Raises InputError if an object's start pose overlaps another body by more than
    START_PENETRATION_TOLERANCE: contact would throw it out at the first step, and the run
    would say nothing of the skills (a position or noise draw next to an obstacle). One
    distance query for every object."""
    scene_graph = scene.scene_graph
    inspector = scene_graph.model_inspector()
    owner = {geometry: name for name, body in scene.objects.items()
             for geometry in inspector.GetGeometries(
                 scene.plant.GetBodyFrameIdOrThrow(body.index()), Role.kProximity)}
    if not owner:
        return
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.0):
        if pair.distance >= -START_PENETRATION_TOLERANCE or not (
                pair.id_A in owner or pair.id_B in owner):
            continue
        name = owner.get(pair.id_A, owner.get(pair.id_B))
        other = pair.id_B if owner.get(pair.id_A) == name else pair.id_A
        start = scenario.objects.get(name, ObjectStart())
        keys = (f"objects.{name}.position" if start.position is not None
                else f"the scene's pose of {name}")
        if start.position_noise > 0:
            keys += (f" with objects.{name}.position_noise {start.position_noise:g} "
                     f"(random_seed {scenario.random_seed})")
        raise InputError(
            f"scenario {scenario.name!r}: {keys}: expected a start pose of {name} clear of "
            f"the other bodies, got one {1e3 * -pair.distance:.1f} mm inside "
            f"{inspector.GetName(other)}"
        )


def make_simulator(built: ScenarioDiagram) -> Simulator:
    """A Simulator of the built diagram with the scenario's simulator_config applied.

    With error control, the integrator throws when its step would fall below 1e-9 s.

    Raises:
        InputError: Drake rejects the simulator_config (Scenario.validate checks it first).
    """
    config = built.scenario.simulator_config
    simulator = Simulator(built.diagram)
    try:
        ApplySimulatorConfig(config, simulator)
    except RuntimeError as e:
        first_line = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"scenario: simulator_config: {first_line}") from None
    if config.use_error_control:
        integrator = simulator.get_mutable_integrator()
        integrator.set_requested_minimum_step_size(1e-9)
        integrator.set_throw_on_minimum_step_size_violation(True)
    return simulator


def simulate(
    built: ScenarioDiagram,
    *,
    simulator: Simulator | None = None,
    progress: Callable[[float], None] | None = None,
    wall_timeout: float | None = None,
    start_state: bool = True,
) -> tuple[Simulator, float, SimulationDivergedError | None]:
    """Runs the scenario's simulation to its duration, on ``simulator`` (default a new one
    from :func:`make_simulator`), from the scenario's start state (:func:`initialize_context`;
    ``start_state=False``: the simulator's context holds it already).

    The monitor checks every step that the plant state is finite; the error-controlled
    integrator of the continuous states throws when its step would fall below 1e-9 s. Either
    stops the run with a :class:`SimulationDivergedError` saying when and in which system,
    which is returned (not raised) together with the simulator, so the caller can still save
    what was logged.

    Returns:
        (simulator, wall time in s, the error or None).
    """
    scenario = built.scenario
    if simulator is None:
        simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    if start_state:
        initialize_context(scenario, built.scene, context)
    plant = built.scene.plant
    start = time.perf_counter()
    decided = _OutcomeCheck(built) if scenario.stop_when is not None else None

    def monitor(root_context):
        t = root_context.get_time()
        x = plant.GetMyContextFromRoot(root_context).get_discrete_state_vector().CopyToVector()
        if not np.all(np.isfinite(x)):
            raise SimulationDivergedError(
                f"t = {t:.4f} s: the plant state of '{plant.get_name()}' is not finite"
            )
        if decided is not None and decided(root_context):
            raise _RunDecidedError
        if wall_timeout is not None and time.perf_counter() - start > wall_timeout:
            raise SimulationDivergedError(
                f"t = {t:.4f} s: the run exceeded its wall-clock limit of {wall_timeout:g} s"
            )
        if progress is not None:
            progress(t)
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    error = None
    try:
        simulator.Initialize()
        advance_with_changes(simulator, scenario.duration, built.friction_changes)
    except _RunDecidedError:
        pass
    except SimulationDivergedError as e:
        error = e
    except RuntimeError as e:
        # Drake's own failures (e.g. the SAP solver meeting NaN) come as RuntimeError; their
        # first sentence says what failed.
        text = str(e).strip() or type(e).__name__
        message = text.splitlines()[0].split(". ")[0].rstrip(".")
        error = SimulationDivergedError(
            f"t = {context.get_time():.4f} s: the simulation stopped in Drake: {message}"
        )
    return simulator, time.perf_counter() - start, error


class _RunDecidedError(Exception):
    """Raised by the monitor of :func:`simulate` to end a run whose outcome is decided."""


class _OutcomeCheck:
    """Whether a run's outcome is decided (:class:`~drake_hds.scenario.config.StopWhen`),
    checked every STOP_CHECK_PERIOD from the monitor, after every plant step."""

    def __init__(self, built: ScenarioDiagram):
        self._built = built
        self._stop = built.scenario.stop_when
        self._height = object_height(built.scene, built.target)
        self._next_check = 0.0
        self._held_since: float | None = None

    def __call__(self, root_context) -> bool:
        t = root_context.get_time()
        if t < self._next_check:
            return False
        self._next_check = t + STOP_CHECK_PERIOD - 1e-9
        built, stop = self._built, self._stop
        expected = len(built.scenario.disturbances)
        happened = built.disturbances(root_context)
        if len(happened) < expected or any(t < d.start + d.duration for d in happened):
            self._held_since = None
            return False
        plant = built.scene.plant
        plant_context = plant.GetMyContextFromRoot(root_context)
        height = self._height.CalcY(plant, plant_context)[0]
        if stop.off_table and height <= -LEFT_TABLE_DEPTH:
            return True
        if stop.lifted_for is None:
            return False
        held = height >= SUCCESS_HEIGHT and len(
            fingers_touching(built.scene, plant_context, built.target)) >= SUCCESS_FINGERS
        if not held:
            self._held_since = None
            return False
        if self._held_since is None:
            self._held_since = t
        return t - self._held_since >= stop.lifted_for - 1e-9


def reference_activations(built: ScenarioDiagram, context) -> dict[str, np.ndarray] | None:
    """The activations of every primitive and skill in the scenario's run without its
    disturbances (the same seed and start), up to REACTION_WINDOW after the first
    disturbance began in the run in ``context``: the reference of ``reaction_time``. None
    without a disturbance that happened, or if the reference run diverges."""
    scenario = built.scenario
    happened = built.disturbances(context)
    if not happened:
        return None
    start = min(d.start for d in happened)
    until = min(scenario.duration, max(start, scenario.activation_time) + metrics.REACTION_WINDOW)
    undisturbed = dataclasses.replace(scenario, disturbances=[], duration=until, stop_when=None)
    reference = build_scenario_diagram(undisturbed, meshcat=None)
    simulator, _, error = simulate(reference)
    if error is not None:
        return None
    root = simulator.get_context()
    return {key.removesuffix(".activation"): sink.FindLog(root).data()[0]
            for key, sink in reference.logs.items() if key.endswith(".activation")}


def run_scenario(
    scenario: Scenario,
    *,
    out_dir: str | Path,
    meshcat: Meshcat | None = None,
    progress: bool = True,
    wall_timeout: float | None = None,
    figures: bool = True,
    overrides: Sequence[str] = (),
) -> dict:
    """Builds, simulates and writes a scenario's results into ``out_dir``.

    Writes ``summary.json``, ``signals.npz`` and, with ``figures`` (the default), the Fig. 5
    style figures (``<skill>.png`` per activation dynamics), with disturbances the Fig. 6 style
    ``activations.png``, with a predictor the Fig. 7 style figure
    (``<skill>.predicted_cost.png`` per activation dynamics with w_c != 0), for a sequence that
    re-entered an earlier stage ``<skill>.reentry.png`` (its primitives' prediction errors and
    activations and the object's height), ``diagram.dot`` and, where Graphviz is installed,
    ``diagram.svg``; ``replay.html`` with a Meshcat. Without ``figures`` (a sweep's trial) only
    the summary and the signals, from which every figure can be drawn later. The figures' titles
    name the scenario and ``overrides``, the ``--set`` texts it was loaded with
    (:func:`~drake_hds.scenario.figures.run_title`; they are not part of the scenario, whose
    dumped YAML says what a run is). Bad input raises :class:`InputError` before ``out_dir`` is
    created. The files are written into a staged directory that replaces ``out_dir`` only when
    all are written (:func:`drake_hds._io.staged_directory`): ``out_dir`` holds either the whole
    previous run or the whole new one (Ctrl-C leaves the previous), and files in it that no run
    wrote are kept. If the simulation diverges, what was logged up to then is still written, the
    summary says ``"success": false`` with the error, and the error is raised afterwards.

    Returns:
        The summary.
    """
    from drake_hds._io import staged_directory, write_atomically, write_json
    from drake_hds.outputs.diagram_graph import GRAPHVIZ_HINT, write_diagram_graph

    out_dir = Path(out_dir)
    # Everything that reads the scenario (the diagram, the simulator settings) before the
    # first file is written: bad input leaves no output behind.
    built = build_scenario_diagram(scenario, meshcat=meshcat)
    simulator = make_simulator(built)
    # The start state now, once: a start pose inside another body is bad input, reported
    # before anything is written.
    initialize_context(scenario, built.scene, simulator.get_mutable_context())
    with staged_directory(out_dir) as stage:
        if figures and write_diagram_graph(built.diagram, stage / "diagram.dot") is None:
            print(GRAPHVIZ_HINT, file=sys.stderr)
        if meshcat is not None:
            meshcat.StartRecording(frames_per_second=30.0,
                                   set_visualizations_while_recording=True)
        bar = ProgressBar(scenario.duration) if progress else None
        simulator, wall_time, error = simulate(
            built, simulator=simulator, progress=bar.update if bar else None,
            wall_timeout=wall_timeout, start_state=False,
        )
        if bar:
            bar.close()
        context = simulator.get_context()
        # A diverged run's signals end in NaN; its summary and figures say so without
        # numpy's warnings.
        with np.errstate(all="ignore"), warnings.catch_warnings():
            if error is not None:
                warnings.simplefilter("ignore", RuntimeWarning)
            signals = collect_signals(built, context)
            reference = (reference_activations(built, context)
                         if error is None and scenario.disturbances else None)
            summary = summarize(built, signals, context, wall_time=wall_time, error=error,
                                reference=reference)
            write_atomically(stage / "signals.npz", lambda tmp: np.savez_compressed(
                tmp.open("wb"), **signals))
            if figures:
                write_figures(built, signals, summary, stage, overrides=overrides)
        if meshcat is not None:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            html = meshcat.StaticHtml()
            write_atomically(stage / "replay.html", lambda tmp: tmp.write_text(html))
        write_json(stage / "summary.json", summary)
    if error is not None:
        raise error
    return summary
