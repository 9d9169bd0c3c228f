"""``drake-hds bench``: the cost of the skill hierarchy against the physics it drives.

All runs use the same scenario (scene, start state, plant and simulator configs) and the same
simulated duration:

- **plant alone**: the scene with a trivial controller of Drake's C++ systems, a joint PD
  holding the start configuration plus its gravity torque (no Python system in the loop; the
  hand never touches the book, so this is the cost of free motion only);
- **hierarchy**: the scenario's whole diagram (task coordinates, MPs, activation dynamics,
  controller), with no signal loggers and no visualizer;
- **physics floor**: the same scenario's plant alone, driven by the actuation the hierarchy
  applied at every plant step, replayed by C++ systems only (a TrajectorySource of a
  zero-order hold). It goes through the same motion and the same contacts as the hierarchy
  (the grasp, the lift), so ``overhead_ratio`` = hierarchy wall / floor wall is what the
  Python hierarchy costs on top of the physics it needs.

The actuation is recorded in a first run of the hierarchy (a simulator monitor reads the
plant's actuation input at every plant step; it also notes the first time a hand body touches
the book). The timed hierarchy run that follows has no monitor, then the floor replays the
recording; these two run back to back so that machine load affects both alike. Each timed run
is split at the contact start: the simulator is advanced to it, then to the end, and each
segment is timed (``before_contact``, ``in_contact``: simulated and wall seconds, real-time
factor, ms per plant step). ``physics_floor.final_position_error`` is the largest difference
between the floor's final generalized positions and the hierarchy's: the replay reproduces the
run (0 up to rounding). Pushes of the scenario's ``disturbances`` are replayed as generalized
forces (J^T F at each step), also from a TrajectorySource; its friction changes are applied to
the replay as to the hierarchy's run.

With the scenario's predictor on (the default), the hierarchy's figures include its
look-ahead; ``predictor`` gives its own: ``num_predictions``, ``wall_time`` (the updates' wall
time in the timed run), ``ms_per_horizon`` (wall milliseconds per second of horizon) and
``share`` (of the hierarchy's wall time); ``overhead_ratio_without_predictor`` is the overhead
ratio of the rest.

``callbacks_per_step`` is the table of the project's callbacks in the recording run, per kind
of system: calls and exclusive microseconds per plant step (:mod:`drake_hds.instrument`; the
look-ahead's copies of the systems under ``"Predictor/<kind>"``). The counting wrappers cost
about a microsecond per call, which is why the timed run has none.

``profile`` gives the functions where the timed hierarchy run spends its time (cProfile, by
own time).
"""

from __future__ import annotations

import contextlib
import cProfile
import dataclasses
import io
import pstats
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import Adder, ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_hds.disturbances import FrictionChange, FrictionChanges, Push, advance_with_changes
from drake_hds.errors import InputError, SimulationDivergedError
from drake_hds.instrument import counting
from drake_hds.progress import ProgressBar
from drake_hds.robot import (
    JointPdController,
    JointPdGains,
    RobotScene,
    add_robot_scene,
    hand_contact_forces,
)
from drake_hds.scenario import (
    Scenario,
    build_scenario_diagram,
    initialize_context,
    make_simulator,
    scenario_disturbances,
    scenario_target,
)


def count_python_systems(diagram: Diagram) -> int:
    """The leaf systems of ``diagram`` (inside sub-diagrams too) written in Python."""
    count = 0
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            count += count_python_systems(system)
        elif not type(system).__module__.startswith("pydrake"):
            count += 1
    return count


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


@dataclass
class ActuationRecording:
    """What the plant received from the hierarchy at its steps t_k = k h, k = 0 .. N - 1.

    Attributes:
        time_step: the plant step h [s].
        actuation: (N, 11) the actuation input at t_k, N m.
        generalized_force: (N, nv) the scenario's pushes as generalized forces at t_k, or None
            without disturbances.
        contact_time: the first plant step time [s] at which a hand body touches the book
            (a hand-book pair in the plant's contact results), or None.
        final_positions: (nq,) the plant's generalized positions at the end.
        wall_time: wall seconds of the recording run (with its monitor).
        callbacks: with ``count_callbacks``, the project's callbacks in the recording run per
            kind of system (``instrument.CallbackCounts.table``): ``calls`` and exclusive
            ``us`` per plant step, the look-ahead's under ``"Predictor/<kind>"``; else None.
    """

    time_step: float
    actuation: np.ndarray
    generalized_force: np.ndarray | None
    contact_time: float | None
    final_positions: np.ndarray
    wall_time: float
    callbacks: dict[str, dict[str, float]] | None = None

    @property
    def duration(self) -> float:
        """The simulated time the recording covers [s]."""
        return len(self.actuation) * self.time_step

    def save(self, path) -> None:
        """Writes the recording as ``.npz``."""
        np.savez_compressed(
            path, time_step=self.time_step, actuation=self.actuation,
            generalized_force=(np.zeros((0, 0)) if self.generalized_force is None
                               else self.generalized_force),
            contact_time=np.nan if self.contact_time is None else self.contact_time,
            final_positions=self.final_positions, wall_time=self.wall_time,
        )

    @classmethod
    def load(cls, path) -> ActuationRecording:
        """Reads a recording written by :meth:`save`."""
        with np.load(path) as data:
            contact = float(data["contact_time"])
            force = data["generalized_force"]
            return cls(
                time_step=float(data["time_step"]), actuation=data["actuation"],
                generalized_force=force if force.size else None,
                contact_time=None if np.isnan(contact) else contact,
                final_positions=data["final_positions"], wall_time=float(data["wall_time"]),
            )


def _push_generalized_force(scene: RobotScene, scenario: Scenario, plant_context,
                            t: float) -> np.ndarray:
    """The generalized force (nv,) of the scenario's pushes active at ``t``: J^T F, with the
    same activity test as :class:`drake_hds.disturbances.PushDisturbances`."""
    plant = scene.plant
    tau = np.zeros(plant.num_velocities())
    for push in scenario_disturbances(scenario, Push, scenario_target(scenario, scene)).values():
        if not push.start <= t < push.start + push.duration:
            continue
        body = (plant.GetBodyByName(push.body, plant.GetModelInstanceByName(push.model))
                if push.model else plant.GetBodyByName(push.body))
        J = plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, body.body_frame(),
            np.asarray(push.point, dtype=float), plant.world_frame(), plant.world_frame(),
        )
        tau += J.T @ np.r_[np.asarray(push.torque, dtype=float), np.asarray(push.force, float)]
    return tau


def record_actuation(scenario: Scenario, *, duration: float | None = None,
                     count_callbacks: bool = False,
                     progress: Callable[[float], None] | None = None) -> ActuationRecording:
    """Runs the scenario's hierarchy once and records the plant's actuation at every plant
    step (and the contact start, see :class:`ActuationRecording`); ``count_callbacks`` also
    counts and times the project's callbacks (:mod:`drake_hds.instrument`), ``progress`` is
    called with the time after every plant step.

    Raises:
        SimulationDivergedError: the run diverged.
    """
    duration = scenario.duration if duration is None else duration
    scenario = dataclasses.replace(scenario, duration=duration)
    with counting() if count_callbacks else contextlib.nullcontext() as counts:
        built = build_scenario_diagram(scenario, meshcat=None, log_signals=False)
    plant = built.scene.plant
    h = float(scenario.plant_config.time_step)
    num_steps = int(round(duration / h))
    actuation = np.full((num_steps, plant.num_actuated_dofs()), np.nan)
    forces = (np.zeros((num_steps, plant.num_velocities()))
              if any(isinstance(d, Push) for d in scenario.disturbances) else None)
    contact = [None]
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    initialize_context(scenario, built.scene, context)

    def monitor(root_context):
        t = root_context.get_time()
        k = int(round(t / h))
        # Called after Initialize and after every simulator step; a plant step is due at
        # every multiple of h, and the plant reads its inputs from this same context then.
        if k >= num_steps or abs(t - k * h) > 1e-6 * h:
            return EventStatus.Succeeded()
        plant_context = plant.GetMyContextFromRoot(root_context)
        actuation[k] = plant.get_actuation_input_port().Eval(plant_context)
        if forces is not None:
            forces[k] = _push_generalized_force(built.scene, scenario, plant_context, t)
        if contact[0] is None and hand_contact_forces(built.scene, plant_context,
                                                                built.target):
            contact[0] = round(k * h, 12)
        if progress is not None:
            progress(t)
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    start = time.perf_counter()
    simulator.Initialize()
    if counts is not None:
        counts.reset()  # the initialisation is not a step
    advance_with_changes(simulator, duration, built.friction_changes)
    wall = time.perf_counter() - start
    q = plant.GetPositions(plant.GetMyContextFromRoot(context))
    if not np.all(np.isfinite(actuation)) or not np.all(np.isfinite(q)):
        raise SimulationDivergedError("the recorded hierarchy run did not reach its end finitely")
    return ActuationRecording(
        time_step=h, actuation=actuation, generalized_force=forces, contact_time=contact[0],
        final_positions=q, wall_time=wall,
        callbacks=counts.table(num_steps) if counts is not None else None,
    )


def _zero_order_hold(recording_values: np.ndarray, h: float) -> PiecewisePolynomial:
    """A zero-order hold with value k on [t_k - h/2, t_k + h/2): a plant step at t_k (or at
    t_k up to rounding of the simulator's time) reads value k."""
    n = len(recording_values)
    breaks = (np.arange(n + 1) - 0.5) * h
    samples = np.vstack([recording_values, recording_values[-1:]]).T
    return PiecewisePolynomial.ZeroOrderHold(breaks, samples)


@dataclass
class Replay:
    """A built physics-floor diagram, ready to be timed."""

    simulator: Simulator
    scene: RobotScene
    num_python_systems: int
    friction_changes: FrictionChanges | None = None


def build_replay(scenario: Scenario, recording: ActuationRecording) -> Replay:
    """The scenario's plant driven by the recorded actuation (and pushes), C++ systems only,
    with the scenario's start state and simulator settings (not yet initialised).

    ``scenario`` may differ from the recorded one in its plant config or scene (e.g. to time
    another contact model on the same actuation); its plant step must be the recording's.
    """
    if abs(scenario.plant_config.time_step - recording.time_step) > 1e-12:
        raise ValueError(
            f"build_replay: plant step {scenario.plant_config.time_step} s, the recording's is "
            f"{recording.time_step} s"
        )
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scenario.scene, plant_config=scenario.plant_config)
    h = recording.time_step
    source = builder.AddNamedSystem(
        "recorded_actuation", TrajectorySource(_zero_order_hold(recording.actuation, h))
    )
    builder.Connect(source.get_output_port(), scene.plant.get_actuation_input_port())
    if recording.generalized_force is not None:
        pushes = builder.AddNamedSystem(
            "recorded_pushes", TrajectorySource(_zero_order_hold(recording.generalized_force, h))
        )
        builder.Connect(pushes.get_output_port(),
                        scene.plant.get_applied_generalized_force_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    initialize_context(scenario, scene, simulator.get_mutable_context())
    changes = scenario_disturbances(scenario, FrictionChange, scenario_target(scenario, scene))
    friction_changes = (
        FrictionChanges(scene.plant, scene.scene_graph, list(changes.values()),
                        where=list(changes)) if changes else None
    )
    return Replay(simulator=simulator, scene=scene,
                  num_python_systems=count_python_systems(diagram),
                  friction_changes=friction_changes)


def _segment(sim_time: float, wall_time: float, h: float) -> dict:
    steps = int(round(sim_time / h))
    return {
        "sim_time": sim_time,
        "wall_time": wall_time,
        "real_time_factor": sim_time / wall_time if wall_time > 0 else None,
        "num_steps": steps,
        "ms_per_step": 1e3 * wall_time / steps if steps else None,
    }


def time_segments(simulator: Simulator, boundaries: list[float], h: float,
                  changes: FrictionChanges | None = None) -> dict:
    """Initialises ``simulator``, advances it to each boundary in turn (applying
    ``changes`` on the way) and times each segment (Initialize is not timed).

    Returns:
        ``{"sim_time", "wall_time", "real_time_factor", "ms_per_step", "segments": [...]}``,
        a segment as :func:`_segment` gives it.
    """
    simulator.Initialize()
    segments = []
    t = simulator.get_context().get_time()
    for end in boundaries:
        start = time.perf_counter()
        advance_with_changes(simulator, end, changes)
        segments.append(_segment(end - t, time.perf_counter() - start, h))
        t = end
    total = _segment(sum(s["sim_time"] for s in segments),
                     sum(s["wall_time"] for s in segments), h)
    return {**total, "segments": segments}


def _split(timed: dict, has_contact: bool) -> dict:
    """The figures of a run timed at [contact, end] (or [end] without contact)."""
    segments = timed.pop("segments")
    h_none = {"sim_time": 0.0, "wall_time": 0.0, "real_time_factor": None, "num_steps": 0,
              "ms_per_step": None}
    if has_contact:
        timed["before_contact"], timed["in_contact"] = segments
    else:
        timed["before_contact"], timed["in_contact"] = segments[0], h_none
    return timed


def run_bench(scenario: Scenario, *, duration: float | None = None, profile: int = 0,
              progress: bool = False) -> dict:
    """Measures the plant alone, the full hierarchy and the physics floor on ``scenario``;
    returns the figures (see the module docstring and ``drake-hds bench --help``).
    ``progress`` names each run on stderr as it starts and shows the recording run's
    progress (:class:`~drake_hds.progress.ProgressBar`)."""
    stage = _stage_printer(progress)
    for k, d in enumerate(scenario.disturbances):
        if d.after:
            raise InputError(
                f"bench: disturbances[{k}].after: expected \"\" (the physics floor replays "
                f"disturbances at fixed times), got {d.after!r}")
    duration = scenario.duration if duration is None else duration
    scenario = dataclasses.replace(scenario, duration=duration)
    h = float(scenario.plant_config.time_step)
    stage("the plant alone")
    plant_wall = _plant_alone_wall_time(scenario, duration)
    stage("recording the hierarchy's actuation (callbacks counted)")
    bar = ProgressBar(duration, label="bench: recording") if progress else None
    try:
        recording = record_actuation(scenario, count_callbacks=True,
                                     progress=bar.update if bar else None)
    finally:
        if bar:
            bar.close()
    t_contact = recording.contact_time
    has_contact = t_contact is not None and 0.0 < t_contact < duration
    boundaries = [t_contact, duration] if has_contact else [duration]

    stage("timing the hierarchy")
    built = build_scenario_diagram(scenario, meshcat=None, log_signals=False)
    simulator = make_simulator(built)
    initialize_context(scenario, built.scene, simulator.get_mutable_context())
    profiler = cProfile.Profile() if profile else None
    if profiler:
        profiler.enable()
    hierarchy = time_segments(simulator, boundaries, h, built.friction_changes)
    if profiler:
        profiler.disable()
    plant = built.scene.plant
    q_hierarchy = plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()))
    if not np.all(np.isfinite(q_hierarchy)):
        raise SimulationDivergedError("the timed hierarchy run did not reach its end finitely")

    stage("timing the physics floor")
    replay = build_replay(scenario, recording)
    floor = time_segments(replay.simulator, boundaries, h, replay.friction_changes)
    floor_plant = replay.scene.plant
    q_floor = floor_plant.GetPositions(floor_plant.GetMyContextFromRoot(
        replay.simulator.get_context()))
    floor["final_position_error"] = float(np.max(np.abs(q_floor - recording.final_positions)))
    floor["num_python_systems"] = replay.num_python_systems

    hierarchy, floor = _split(hierarchy, has_contact), _split(floor, has_contact)
    figures = {
        "scenario": scenario.name,
        "sim_time": duration,
        "time_step": h,
        "contact_time": t_contact if has_contact else None,
        "plant_alone": {"wall_time": plant_wall, "real_time_factor": duration / plant_wall},
        "hierarchy": hierarchy,
        "physics_floor": floor,
        "recording": {"wall_time": recording.wall_time,
                      "real_time_factor": duration / recording.wall_time},
        "cost_ratio": hierarchy["wall_time"] / plant_wall,
        "overhead_ratio": hierarchy["wall_time"] / floor["wall_time"],
        "num_python_systems": count_python_systems(built.diagram),
        "callbacks_per_step": recording.callbacks,
    }
    predictor = built.predictor
    if predictor is not None and predictor.num_predictions:
        config = predictor.lookahead.config
        wall = predictor.prediction_wall_time
        figures["predictor"] = {
            "period": config.period,
            "horizon": config.horizon,
            "step": config.step,
            "robot_model": config.robot_model,
            "num_predictions": predictor.num_predictions,
            "wall_time": wall,
            "ms_per_horizon": 1e3 * wall / predictor.num_predictions / config.horizon,
            "share": wall / hierarchy["wall_time"],
        }
        figures["overhead_ratio_without_predictor"] = (
            (hierarchy["wall_time"] - wall) / floor["wall_time"])
    if has_contact:
        figures["overhead_ratio_before_contact"] = (
            hierarchy["before_contact"]["wall_time"] / floor["before_contact"]["wall_time"])
        figures["overhead_ratio_in_contact"] = (
            hierarchy["in_contact"]["wall_time"] / floor["in_contact"]["wall_time"])
    if profiler:
        stream = io.StringIO()
        pstats.Stats(profiler, stream=stream).sort_stats("tottime").print_stats(profile)
        figures["profile"] = stream.getvalue()
    return figures


def _stage_printer(enabled: bool) -> Callable[[str], None]:
    """A function that prints ``bench: <stage> ...`` on stderr when ``enabled``."""
    if not enabled:
        return lambda _: None

    def stage(text: str) -> None:
        print(f"bench: {text} ...", file=sys.stderr, flush=True)

    return stage


def format_figures(figures: dict) -> str:
    """The figures of :func:`run_bench` as a few lines of text."""

    def run(label: str, f: dict) -> list[str]:
        lines = [f"  {label}: real-time factor {f['real_time_factor']:.2f} "
                 f"({f['wall_time']:.1f} s wall"
                 + (f", {f['ms_per_step']:.3f} ms per plant step)" if "ms_per_step" in f else ")")]
        for key in ("before_contact", "in_contact"):
            seg = f.get(key)
            if seg and seg["num_steps"]:
                lines.append(f"    {key.replace('_', ' ')}: {seg['sim_time']:.3f} s simulated, "
                             f"{seg['wall_time']:.2f} s wall, real-time factor "
                             f"{seg['real_time_factor']:.2f}, {seg['ms_per_step']:.3f} ms/step")
        return lines

    contact = figures["contact_time"]
    lines = [f"{figures['scenario']}, {figures['sim_time']:g} s simulated, first contact "
             f"of the hand with the object {'none' if contact is None else f'at {contact:.3f} s'}"]
    lines += run(f"full hierarchy ({figures['num_python_systems']} Python systems)",
                 figures["hierarchy"])
    lines += run("physics floor (its actuation replayed, C++ only)", figures["physics_floor"])
    lines += run("plant alone (C++ joint PD + gravity torque, no contact)",
                 figures["plant_alone"])
    lines.append(f"  overhead ratio hierarchy / physics floor: {figures['overhead_ratio']:.2f}"
                 + (f" (before contact {figures['overhead_ratio_before_contact']:.2f}, in "
                    f"contact {figures['overhead_ratio_in_contact']:.2f})"
                    if "overhead_ratio_in_contact" in figures else ""))
    lines.append(f"  cost ratio hierarchy / plant alone: {figures['cost_ratio']:.2f}")
    if "predictor" in figures:
        f = figures["predictor"]
        lines.append(
            f"  predictor ({f['robot_model']}, every {f['period']:g} s, {f['horizon']:g} s "
            f"ahead in {f['step']:g} s steps): {f['num_predictions']} predictions, "
            f"{f['ms_per_horizon']:.1f} ms per 1 s of horizon, {100 * f['share']:.0f}% of the "
            f"hierarchy's wall time (overhead ratio without it "
            f"{figures['overhead_ratio_without_predictor']:.2f})")
    table = figures.get("callbacks_per_step")
    if table:
        lines.append("  the project's callbacks per plant step (recording run; exclusive time):")
        lines += [f"    {kind:<44} {row['calls']:6.1f} calls {row['us']:8.1f} us"
                  for kind, row in table.items() if row["calls"]]
    lines.append(f"  (the recording run with its monitor: {figures['recording']['wall_time']:.1f} "
                 f"s wall; the floor's final positions differ from the hierarchy's by "
                 f"{figures['physics_floor']['final_position_error']:.1e})")
    return "\n".join(lines)
