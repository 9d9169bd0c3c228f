"""Scenarios: what to simulate (scene, start state, skill, disturbances, configs) and running it.

A scenario is a YAML file in ``diagrams/scenarios/`` loaded into :class:`Scenario` with
``yaml_load_typed``; ``--set dotted.key=value`` overrides are layered on top. :func:`run_scenario`
builds the one Diagram (plant, task coordinates, MPs, activation dynamics, controller,
loggers, optionally Meshcat), simulates it and writes the results.
"""


import dataclasses
import math
import sys
import time
import typing
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex, RigidBody
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    GetIntegrationSchemes,
    Simulator,
    SimulatorConfig,
)
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from drake_hds._yaml import apply_overrides, load_typed
from drake_hds.control import TaskSpaceControllerConfig
from drake_hds.coordination import COORDINATORS, BehaviourTreeConfig
from drake_hds.disturbances import (
    DisturbanceTrigger,
    FrictionChange,
    FrictionChanges,
    Push,
    PushDisturbances,
    advance_with_changes,
    on_body,
    resolve_disturbances,
    trigger_names,
)
from drake_hds.errors import InputError, SimulationDivergedError
from drake_hds.outputs import metrics
from drake_hds.outputs.metrics import (
    CONTACT_FORCE,
    LEFT_TABLE_DEPTH,
    SUCCESS_FINGERS,
    SUCCESS_HEIGHT,
)
from drake_hds.paths import DIAGRAMS_DIR as DIAGRAMS_DIR  # the shipped files, as before
from drake_hds.paths import SCENARIOS_DIR as SCENARIOS_DIR
from drake_hds.paths import find_skill_spec
from drake_hds.prediction import AddPredictor, PredictionCost, Predictor, PredictorConfig
from drake_hds.primitives.task_coordinates import HeightAboveTable
from drake_hds.progress import ProgressBar as ProgressBar  # simulate's, as before
from drake_hds.robot import (
    POSTURES,
    RobotScene,
    add_robot_scene,
    default_plant_config,
    hand_contact_forces,
    set_robot_configuration,
)
from drake_hds.skills import SkillHierarchyDiagram, add_skill_hierarchy, load_skill_spec
from drake_hds.skills.build import hull_points

#: The values of MultibodyPlantConfig.contact_model that Drake accepts (AddMultibodyPlant
#: throws on any other); pydrake has no function that lists them.
CONTACT_MODELS: tuple[str, ...] = ("point", "hydroelastic", "hydroelastic_with_fallback")
#: The values of MultibodyPlantConfig.contact_surface_representation that Drake accepts.
CONTACT_SURFACE_REPRESENTATIONS: tuple[str, ...] = ("triangle", "polygon")


#: The plant step of a scenario unless it says otherwise [s].
DEFAULT_TIME_STEP: float = 1e-3


def _default_plant_config() -> MultibodyPlantConfig:
    """The scene's plant settings (:func:`drake_hds.robot.default_plant_config`) at a 1 ms step.

    A 2 ms step (the real WAM's control period, ``--set plant_config.time_step=0.002``) halves
    the cost of a run, since every step costs about the same, and the upright grasp holds at
    it (``tests/test_simulate_grasp.py``). It is not the default because the hand's virtual
    inertia must be halved with it (see Scenario.controller), so the fingers squeeze half as
    hard, and two of the twelve flat-book poses of ``benchmarks/bench_workspace.py`` then
    lose the book in the slide.
    """
    config = default_plant_config()
    config.time_step = DEFAULT_TIME_STEP
    return config


def _default_simulator_config() -> SimulatorConfig:
    """The simulator's settings: explicit Euler at most at the plant's step.

    With the default ``hierarchy_time_step`` every state of a run is discrete (the plant, the
    MPs and ADs, which step with it), and the integrator has nothing to integrate. With
    ``hierarchy_time_step: 0`` the MP and AD states are continuous, and this integrates them:
    their fastest time constant is the cost-inhibition rise of 10 ms, so one Euler step per
    plant step is stable and accurate enough (an error-controlled scheme also works, e.g.
    ``runge_kutta3`` with ``use_error_control: true``).
    """
    return SimulatorConfig(
        integration_scheme="explicit_euler", max_step_size=DEFAULT_TIME_STEP,
        use_error_control=False, target_realtime_rate=0.0, publish_every_time_step=False,
    )


@dataclass
class StopWhen:
    """When a run ends before its ``duration``: once its outcome cannot change.

    Checked every :data:`STOP_CHECK_PERIOD` of simulated time, and only once every
    disturbance of the scenario has happened and its window has ended (a disturbance still
    to come could change the outcome):

    - ``lifted_for``: the object has been held for this long [s]: at every check, its lowest
      point at least SUCCESS_HEIGHT above the table top and at least SUCCESS_FINGERS fingers
      touching it (the summary's ``success`` condition). Null: not checked.
    - ``off_table``: the object has fallen LEFT_TABLE_DEPTH below the table top (the
      summary's ``left_table``): out of every skill's reach.

    A stopped run's summary says so (``stopped``: when and why). Its outcome keys are those of
    the full run (``success``, ``skill``, ``lift_time``, ``left_table``, ``dropped``,
    ``disturbance_time``, ``disturbance_windows``, ``reaction_time``, ``regrasp_count`` and the
    events, all of which happen before the stop: ``tests/test_scenario.py`` checks it);
    ``final_object_height``, ``fingers_in_contact``, ``sim_time`` and ``hand_rms_jerk`` are
    those at the stop.
    """

    lifted_for: float | None = 1.0
    off_table: bool = True

    def validate(self, fail: Callable[[str, str, object], NoReturn]) -> None:
        if self.lifted_for is not None and not (
                math.isfinite(self.lifted_for) and self.lifted_for >= 0):
            fail("stop_when.lifted_for", "null or a time >= 0 s", self.lifted_for)


#: How often [s of simulated time] a run with ``stop_when`` checks whether it is decided.
STOP_CHECK_PERIOD: float = 0.01


@dataclass
class ObjectStart:
    """Where one of the scene's objects starts (a value of the scenario's ``objects``).

    Attributes:
        position: its body frame's world position at t = 0 [m]; null: the scene's.
        rpy_deg: its world roll-pitch-yaw at t = 0 [deg]; null: the scene's.
        position_noise: standard deviation [m] of a random horizontal offset, drawn from the
            scenario's ``random_seed`` (0: none); the objects draw in the scene's order.
    """

    position: list[float] | None = None
    rpy_deg: list[float] | None = None
    position_noise: float = 0.0


@dataclass
class Scenario:
    """One simulation run.

    Attributes:
        name: shown in the summary and figures (default: the file's stem).
        skill_spec: the skill hierarchy, a file name in ``diagrams/`` or a path.
        scene: a scene name of :mod:`drake_hds.robot` (a file ``models/scenes/<name>.dmd.yaml``)
            or a ``*.dmd.yaml`` path; required.
        activation_time: when the root skill's activation steps from 0 to 1 [s], before
            ``duration``; the only time-based input of the hierarchy. ``.inf``: the root is
            never activated (the scene alone, e.g. to watch a disturbance).
        duration: simulated time [s].
        start_posture: the named arm posture at t = 0 (:data:`drake_hds.robot.POSTURES`;
            ``"ready"``: the hand raised in front of the robot, at least 30 cm from the
            objects anywhere in the workspace, so the reach is part of the skill).
        q_arm_start: (7,) arm joint angles at t = 0 [rad], instead of ``start_posture``.
        q_hand_start: (4,) spread and flexion angles at t = 0 [rad]; default open.
        objects: where the scene's objects start, by model name (``{book: {position:
            [0.74, -0.28, 0.87]}}``, :class:`ObjectStart`); an object not named keeps the
            scene's pose. A start pose more than 1 mm inside another body is an input error.
        disturbances: physical disturbances during the run: pushes on bodies (untagged
            items, :class:`~drake_hds.disturbances.Push`) and changes of a body's friction
            (``!FrictionChange`` items, :class:`~drake_hds.disturbances.FrictionChange`);
            one that names no body acts on the skill spec's target object.
        spec_overrides: ``dotted.key=value`` overrides of the skill spec, applied in order
            when it is loaded (``--set spec.skills.Frontal.w_p=0`` adds
            ``skills.Frontal.w_p=0``).
        plant_config: the MultibodyPlant (discrete SAP).
        simulator_config: the integrator of the MP and AD continuous states between plant
            steps, and the simulator's settings.
        controller: the task-space inverse-dynamics controller (paper Eq. 2). Its
            ``hand_joint_inertia`` is the value for a 1 ms control step; the run scales it by
            1 ms / step (the plant step, or ``controller_period`` where longer), which keeps
            I_h k dt, the margin of the fingers' explicit torque loop, the same: a 2 ms step
            with the 1 ms value throws a grasped object.
        controller_period: 0: the controller is evaluated whenever the plant steps; > 0: it
            is sampled by a zero-order hold with this period [s], like the real WAM's 500 Hz
            loop (the plant's own step is the same as 0: the hold's sample and the plant's
            step are simultaneous updates, so a hold would only delay the actuation a step).
        hierarchy_time_step: the step [s] at which the MP and AD states advance: null (the
            default) the plant's, so that each of their outputs is computed once per plant
            step (:mod:`drake_hds.skills.build`); 0: continuous state, integrated by
            ``simulator_config``.
        predictor: the look-ahead that predicts the cost C of the current action flow and
            feeds it to the competitive skill (paper Eq. 11). On by default;
            ``predictor.enabled: false`` leaves C = 0.
        coordinator: what switches the primitives on and off: ``"activation_dynamics"``
            (default, the paper's) or ``"behaviour_tree"``, the baseline of
            :mod:`drake_hds.coordination.behaviour_tree`. With the predictor on, the
            look-ahead runs a copy of the tree, and a predicted cost blocks the skill that
            runs (``behaviour_tree.predicted_cost_threshold``).
        behaviour_tree: the tree's tick period, blend time and thresholds (coordinator
            ``behaviour_tree``).
        log_period: sampling period of the logged signals [s], a whole number of plant steps
            (a period between plant steps would add integrator steps of its own; the default
            4 ms suits a 1 and a 2 ms step).
        random_seed: seed of every random choice of the run.
        stop_when: null (the default): the run goes on to ``duration``; a
            :class:`StopWhen`: it ends once its outcome cannot change (``drake-hds sweep``
            sets ``{lifted_for: 1.0, off_table: true}`` where a scenario has none).
    """

    name: str = ""
    skill_spec: str = "grasp_box.yaml"
    scene: str = ""
    activation_time: float = 0.5
    duration: float = 6.0
    start_posture: str = "ready"
    q_arm_start: list[float] | None = None
    q_hand_start: list[float] | None = None
    objects: dict[str, ObjectStart] = field(default_factory=dict)
    disturbances: list[Push | FrictionChange] = field(default_factory=list)
    spec_overrides: list[str] = field(default_factory=list)
    plant_config: MultibodyPlantConfig = field(default_factory=_default_plant_config)
    simulator_config: SimulatorConfig = field(default_factory=_default_simulator_config)
    controller: TaskSpaceControllerConfig = field(default_factory=TaskSpaceControllerConfig)
    controller_period: float = 0.0
    hierarchy_time_step: float | None = None
    predictor: PredictorConfig = field(default_factory=PredictorConfig)
    coordinator: str = "activation_dynamics"
    behaviour_tree: BehaviourTreeConfig = field(default_factory=BehaviourTreeConfig)
    log_period: float = 0.004
    random_seed: int = 0
    stop_when: StopWhen | None = None

    #: Keys that scenarios no longer have -> what replaced them (the loader's error says it).
    REMOVED_KEYS: typing.ClassVar[dict[str, str]] = {
        "hierarchy": "the hierarchy has one build now (drake_hds.skills.build); remove the "
                     "key (hierarchy_time_step sets the step of its states)",
    }
    #: Keys of the form ``<object>_<field>`` -> the key of ``objects`` that replaced them.
    REMOVED_KEY_PATTERNS: typing.ClassVar[dict[str, str]] = {
        rf"(?P<object>\w+?)_{name}": rf"use objects.\g<object>.{name}"
        for name in ("position_noise", "position", "rpy_deg")
    }

    def validate(self, where: str = "scenario") -> None:
        """Raises InputError naming the first field that is not as documented.

        Every value that would only fail once the diagram is built or the simulator started
        is checked here, so that bad input is reported before anything is built or written.
        """

        def fail(key: str, expected: str, got) -> NoReturn:
            raise InputError(f"{where}: {key}: expected {expected}, got {got!r}")

        if not self.scene:
            fail("scene", "a scene name (a file models/scenes/<name>.dmd.yaml) or a path to a "
                 "*.dmd.yaml file", self.scene)
        value = self.activation_time
        if value != math.inf and (not math.isfinite(value) or value < 0):
            fail("activation_time", "a finite number >= 0", value)
        for key in ("duration", "log_period"):
            value = getattr(self, key)
            if not math.isfinite(value) or value <= 0:
                fail(key, "a finite number > 0", value)
        if math.isfinite(self.activation_time) and self.activation_time >= self.duration:
            fail("activation_time", f"a time before the end of the run (duration "
                 f"{self.duration:g} s), or .inf for a root that is never activated",
                 self.activation_time)
        if not math.isfinite(self.controller_period) or self.controller_period < 0:
            fail("controller_period", "a finite period >= 0 s (0: every plant step)",
                 self.controller_period)
        if self.hierarchy_time_step is not None and not (
                math.isfinite(self.hierarchy_time_step) and self.hierarchy_time_step >= 0):
            fail("hierarchy_time_step", "null (the plant's step) or a step >= 0 s (0: "
                 "continuous)", self.hierarchy_time_step)
        try:
            self.predictor.validate()
        except ValueError as e:
            message = str(e).removeprefix("PredictorConfig.")
            raise InputError(f"{where}: predictor.{message}") from None
        if self.coordinator not in COORDINATORS:
            fail("coordinator", f"one of {list(COORDINATORS)}", self.coordinator)
        try:
            self.behaviour_tree.validate()
        except ValueError as e:
            message = str(e).removeprefix("BehaviourTreeConfig.")
            raise InputError(f"{where}: behaviour_tree.{message}") from None
        if self.start_posture not in POSTURES:
            fail("start_posture", f"one of {sorted(POSTURES)}", self.start_posture)
        sized = [("q_arm_start", self.q_arm_start, 7), ("q_hand_start", self.q_hand_start, 4)]
        for name, start in self.objects.items():
            sized += [(f"objects.{name}.position", start.position, 3),
                      (f"objects.{name}.rpy_deg", start.rpy_deg, 3)]
            noise = start.position_noise
            if not math.isfinite(noise) or noise < 0:
                fail(f"objects.{name}.position_noise", "a finite number >= 0", noise)
        for key, value, size in sized:
            if value is not None and (
                len(value) != size or not all(math.isfinite(v) for v in value)
            ):
                fail(key, f"null or a list of {size} finite numbers", value)
        for k, push in enumerate(self.disturbances):
            try:
                push.validate(f"disturbances[{k}]")
            except ValueError as e:
                raise InputError(f"{where}: {e}") from None
        try:
            self.controller.validate()
        except ValueError as e:
            message = str(e).removeprefix("TaskSpaceControllerConfig.")
            raise InputError(f"{where}: controller.{message}") from None
        if self.stop_when is not None:
            self.stop_when.validate(fail)
        self._validate_plant_config(fail)
        self._validate_simulator_config(fail)
        for key, value in (("log_period", self.log_period),
                           ("predictor.period", self.predictor.period),
                           ("behaviour_tree.tick_period", self.behaviour_tree.tick_period)):
            steps = value / self.plant_config.time_step
            if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
                fail(key, f"a whole number of plant steps "
                     f"(plant_config.time_step = {self.plant_config.time_step:g} s)", value)

    def _validate_plant_config(self, fail: Callable[[str, str, object], NoReturn]) -> None:
        """The plant settings that Drake would reject only when the plant is built (with a
        traceback, or for some an abort), and those the scene needs: discrete and SAP."""
        config = self.plant_config
        if not math.isfinite(config.time_step) or config.time_step <= 0:
            fail("plant_config.time_step", "a finite time step > 0 s (the plant is discrete)",
                 config.time_step)
        if config.discrete_contact_approximation != "sap":
            fail("plant_config.discrete_contact_approximation",
                 "'sap' (the hand's couplings are SAP coupler constraints)",
                 config.discrete_contact_approximation)
        if config.contact_model not in CONTACT_MODELS:
            fail("plant_config.contact_model", f"one of {list(CONTACT_MODELS)}",
                 config.contact_model)
        if config.contact_surface_representation not in CONTACT_SURFACE_REPRESENTATIONS:
            fail("plant_config.contact_surface_representation",
                 f"one of {list(CONTACT_SURFACE_REPRESENTATIONS)}",
                 config.contact_surface_representation)
        for key in ("penetration_allowance", "stiction_tolerance"):
            value = getattr(config, key)
            if not math.isfinite(value) or value <= 0:
                fail(f"plant_config.{key}", "a finite number > 0", value)
        value = config.sap_near_rigid_threshold
        if not math.isfinite(value) or value < 0:
            fail("plant_config.sap_near_rigid_threshold", "a finite number >= 0", value)

    def _validate_simulator_config(self, fail: Callable[[str, str, object], NoReturn]) -> None:
        """The simulator settings that ApplySimulatorConfig would reject when the run starts,
        and those that would make it never end (a zero step)."""
        config = self.simulator_config
        schemes = GetIntegrationSchemes()
        if config.integration_scheme not in schemes:
            fail("simulator_config.integration_scheme", f"one of {schemes}",
                 config.integration_scheme)
        if not math.isfinite(config.max_step_size) or config.max_step_size <= 0:
            fail("simulator_config.max_step_size", "a finite step > 0 s", config.max_step_size)
        if not math.isfinite(config.start_time) or config.start_time >= self.duration:
            fail("simulator_config.start_time", f"a finite time < duration ({self.duration:g} s)",
                 config.start_time)
        if not math.isfinite(config.target_realtime_rate) or config.target_realtime_rate < 0:
            fail("simulator_config.target_realtime_rate", "a finite number >= 0 (0: as fast as "
                 "possible)", config.target_realtime_rate)


def resolve_scenario(name_or_path: str | Path) -> Path:
    """The file of a shipped scenario name (``diagrams/scenarios/<name>.yaml``) or a path."""
    text = str(name_or_path)
    shipped = SCENARIOS_DIR / f"{text}.yaml"
    if "/" not in text and not text.endswith((".yaml", ".yml")):
        if shipped.is_file():
            return shipped
        known = sorted(p.stem for p in SCENARIOS_DIR.glob("*.yaml"))
        raise InputError(f"scenario {text!r}: expected one of {known} or a path to a YAML file")
    path = Path(text)
    if not path.is_file():
        raise InputError(f"scenario {text}: no such file")
    return path


def load_scenario(name_or_path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Loads a scenario file, then layers ``dotted.key=value`` overrides on top.

    Raises:
        InputError: naming the file (or the override), the key and what was expected.
    """
    path = resolve_scenario(name_or_path)
    scenario = load_typed(Scenario, filename=path, defaults=Scenario(name=path.stem))
    scenario = override_scenario(scenario, overrides)
    scenario.validate(where=str(path) + (" with the --set overrides" if overrides else ""))
    return scenario


#: The scenario that ``drake-hds simulate`` is shown with, and whose scene the tools that
#: build a scene without a scenario (``render``, ``view``) use by default.
DEFAULT_SCENARIO = "undisturbed"


def default_scene() -> str:
    """The scene of :data:`DEFAULT_SCENARIO`."""
    return load_scenario(DEFAULT_SCENARIO).scene


#: The prefix of an override that reaches the skill spec (``--set spec.skills.Top.tau=[0.2]``).
SPEC_OVERRIDE_PREFIX = "spec."


def override_scenario(scenario: Scenario, overrides: Sequence[str], *,
                      key: str = "--set") -> Scenario:
    """``scenario`` with ``dotted.key=value`` overrides applied in order. One that starts
    with ``spec.`` is added to ``spec_overrides`` (the rest of its text), once the skill spec
    loads with it: a wrong key or value is reported now, as for the scenario's own keys.

    Raises:
        InputError: naming the override (``key`` and its text), the key and what was
            expected.
    """
    result = scenario
    for text in overrides:
        if not text.startswith(SPEC_OVERRIDE_PREFIX):
            result = apply_overrides(result, [text], key=key)
            continue
        spec_overrides = [*result.spec_overrides, text.removeprefix(SPEC_OVERRIDE_PREFIX)]
        load_skill_spec(resolve_skill_spec(result), spec_overrides)
        result = dataclasses.replace(result, spec_overrides=spec_overrides)
    return result


def resolve_skill_spec(scenario: Scenario) -> Path:
    """The skill spec file of ``scenario``: a path, or a file name in ``diagrams/``."""
    return find_skill_spec(scenario.skill_spec, key="scenario: skill_spec")


def _add_root_activation(builder: DiagramBuilder, t_on: float):
    """The root skill's activation: 0 before ``t_on``, 1 from then on (a C++ zero-order-hold
    trajectory: the only time-based input of the hierarchy); ``t_on`` inf: always 0."""
    if not math.isfinite(t_on):
        return builder.AddNamedSystem("root_activation", ConstantVectorSource([0.0]))
    t_end = max(t_on, 0.0) + 1.0
    step = PiecewisePolynomial.ZeroOrderHold(
        [0.0, t_on, t_end] if t_on > 0 else [0.0, t_end], [[0.0, 1.0, 1.0]] if t_on > 0 else
        [[1.0, 1.0]]
    )
    return builder.AddNamedSystem("root_activation", TrajectorySource(step, 0, True))


@dataclass
class ScenarioDiagram:
    """The built diagram of a scenario and the handles needed to run and read it.

    ``target`` is the object that the skill spec names as its target (the scene's only object
    if it names none): the summary's object keys and the disturbances without a body follow
    it; ``target_name`` is its model's name."""

    scenario: Scenario
    diagram: Diagram
    scene: RobotScene
    hierarchy: SkillHierarchyDiagram
    target: RigidBody
    target_name: str
    logs: dict[str, VectorLogSink]
    meshcat: Meshcat | None
    predictor: Predictor | None = None
    friction_changes: FrictionChanges | None = None
    trigger: DisturbanceTrigger | None = None

    @property
    def spec(self):
        return self.hierarchy.spec

    def disturbances(self, context) -> list[Push | FrictionChange]:
        """The scenario's disturbances with absolute start times, as they happened in the run
        in ``context`` (the root context): one that starts after an event, ``start`` after
        its trigger fired; one whose trigger had not fired is left out."""
        disturbances = self.scenario.disturbances
        if self.trigger is None:
            return list(disturbances)
        return resolve_disturbances(disturbances, self.trigger.TriggerTimes(
            self.trigger.GetMyContextFromRoot(context)))


def _control_step(scenario: Scenario) -> float:
    return max(scenario.plant_config.time_step, scenario.controller_period)


def effective_controller_config(scenario: Scenario) -> TaskSpaceControllerConfig:
    """The scenario's controller config with the hand's virtual inertia scaled from its 1 ms
    value to the control step (see Scenario.controller)."""
    config = scenario.controller
    return dataclasses.replace(
        config, hand_joint_inertia=config.hand_joint_inertia * 1e-3 / _control_step(scenario)
    )


def _signal_ports(hierarchy: SkillHierarchyDiagram) -> dict[str, object]:
    """Log key -> output port of the hierarchy's sub-Diagram, for every signal the figures
    and the summary read."""
    ports = {}
    d = hierarchy.diagram
    for name in hierarchy.names:
        ports[f"{name}.activation"] = d.GetOutputPort(f"{name}.activation")
        ports[f"{name}.signals"] = d.GetOutputPort(f"{name}.signals")
    for name in hierarchy.skills:
        # A behaviour tree has no potential, stimulus or cost inhibition.
        for port in ("child_activation", "potential", "stimulus", "stimulus_terms",
                     "cost_inhibition"):
            if d.HasOutputPort(f"{name}.{port}"):
                ports[f"{name}.{port}"] = d.GetOutputPort(f"{name}.{port}")
    return ports


def build_scenario_diagram(
    scenario: Scenario, *, meshcat: Meshcat | None = None, log_signals: bool = True
) -> ScenarioDiagram:
    """Builds the scenario's diagram: scene, skill hierarchy, root activation, disturbances,
    loggers (every activation, potential, stimulus term, g, r, p and the plant state) and,
    if ``meshcat`` is given, a recording Meshcat visualizer."""
    scenario.validate()
    spec = load_skill_spec(resolve_skill_spec(scenario), scenario.spec_overrides)
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scenario.scene, plant_config=scenario.plant_config)
    plant = scene.plant
    target = spec_target(spec, scene)
    target_name = plant.GetModelInstanceName(target.model_instance())
    controller_config = effective_controller_config(scenario)
    step = _add_root_activation(builder, scenario.activation_time)
    triggers = trigger_names(scenario.disturbances)
    _check_triggers(scenario, spec)
    predictor = None
    hierarchy = add_skill_hierarchy(
        builder, spec=spec, scene=scene, time_step=scenario.hierarchy_time_step,
        controller_config=controller_config, controller_period=scenario.controller_period,
        # A trigger reads its primitive's or skill's activation output.
        logging_outputs=log_signals or bool(triggers),
        coordinator=scenario.coordinator, behaviour_tree=scenario.behaviour_tree,
        predicted_cost_period=scenario.predictor.period if scenario.predictor.enabled else 0.0,
    )
    sub = hierarchy.diagram
    builder.Connect(step.get_output_port(), sub.GetInputPort("root_activation"))
    if scenario.predictor.enabled:
        predictor = AddPredictor(
            builder, spec=spec, scene=scene, scene_name=scenario.scene,
            plant_config=scenario.plant_config, controller_config=controller_config,
            config=scenario.predictor, hierarchy=hierarchy,
            root_activation=step.get_output_port(),
            time_step=scenario.plant_config.time_step,
        )
    else:
        cost = builder.AddNamedSystem("no_predicted_cost", ConstantVectorSource(np.zeros(1)))
        builder.Connect(cost.get_output_port(), sub.GetInputPort("predicted_cost"))
    trigger = None
    if triggers:
        trigger = builder.AddNamedSystem(
            "disturbance_trigger",
            DisturbanceTrigger(triggers, period=scenario.plant_config.time_step))
        for name in triggers:
            builder.Connect(sub.GetOutputPort(f"{name}.activation"), trigger.GetInputPort(name))
    pushes = scenario_disturbances(scenario, Push, target)
    friction_changes = None
    try:
        if pushes:
            system = PushDisturbances(plant, list(pushes.values()), where=list(pushes),
                                      triggers=triggers)
            builder.AddNamedSystem("disturbances", system)
            builder.Connect(system.GetOutputPort("applied_spatial_force"),
                            plant.get_applied_spatial_force_input_port())
            if system.HasInputPort("trigger_times"):
                builder.Connect(trigger.GetOutputPort("trigger_times"),
                                system.GetInputPort("trigger_times"))
        changes = scenario_disturbances(scenario, FrictionChange, target)
        if changes:
            friction_changes = FrictionChanges(
                plant, scene.scene_graph, list(changes.values()), where=list(changes),
                trigger=trigger,
            )
    except ValueError as e:
        raise InputError(f"scenario: {e}") from None

    logs: dict[str, VectorLogSink] = {}

    def log(key: str, port, period: float = scenario.log_period) -> None:
        sink = builder.AddNamedSystem(
            f"log:{key}", VectorLogSink(port.size(), publish_period=period)
        )
        builder.Connect(port, sink.get_input_port())
        logs[key] = sink

    log("plant.state", plant.get_state_output_port())
    if log_signals:
        # Every plant step: a torque step at a switch lasts one control step.
        log("actuation", plant.get_net_actuation_output_port(),
            scenario.plant_config.time_step)
    if predictor is not None:
        log("predicted_cost", predictor.get_predicted_cost_output_port())
        log("predicted_first_collision_time", predictor.get_first_collision_time_output_port())
    if log_signals:
        for key, port in _signal_ports(hierarchy).items():
            log(key, port)
    if meshcat is not None:
        # About 30 frames a second, at plant steps: a publish between them would split the
        # integrator's steps of the MP and AD states, and the run would differ (in the last
        # digits, and more where contact amplifies them) from the same run without Meshcat,
        # a sweep's trial.
        h = scenario.plant_config.time_step
        MeshcatVisualizer.AddToBuilder(
            builder, scene.scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration,
                                    publish_period=max(1, round(1 / 30 / h)) * h if h > 0
                                    else 1 / 30),
        )
    diagram = builder.Build()
    diagram.set_name(scenario.name or "scenario")
    return ScenarioDiagram(
        scenario=scenario, diagram=diagram, scene=scene, hierarchy=hierarchy, target=target,
        target_name=target_name, logs=logs, meshcat=meshcat, predictor=predictor,
        friction_changes=friction_changes, trigger=trigger,
    )


def _check_triggers(scenario: Scenario, spec) -> None:
    """Every ``after`` names a primitive or skill of the scenario's skill spec."""
    names = [*spec.primitives, *spec.skills]
    for k, d in enumerate(scenario.disturbances):
        if d.after and d.after not in names:
            raise InputError(
                f"scenario: disturbances[{k}].after: expected \"\" or a primitive or skill of "
                f"{scenario.skill_spec} ({', '.join(names)}), got {d.after!r}")


def spec_target(spec, scene: RobotScene) -> RigidBody:
    """The body of the object that ``spec`` names as its ``target`` (the scene's only object
    if it names none). Raises InputError naming the spec's key."""
    return scene.object_body(spec.target or None, key=f"{spec.source}: target")


def scenario_target(scenario: Scenario, scene: RobotScene) -> RigidBody:
    """:func:`spec_target` of the scenario's skill spec (with its overrides) in ``scene``."""
    return spec_target(load_skill_spec(resolve_skill_spec(scenario), scenario.spec_overrides),
                       scene)


def scenario_disturbances(scenario: Scenario, kind: type, target: RigidBody
                          ) -> dict[str, object]:
    """The scenario's disturbances of one kind (:class:`Push` or :class:`FrictionChange`),
    keyed by their place in the file (``"disturbances[k]"``), in order; one that names no
    body acts on ``target``."""
    return {f"disturbances[{k}]": on_body(d, target) for k, d in enumerate(scenario.disturbances)
            if isinstance(d, kind)}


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
    for name, body in scene.objects.items():
        _check_object_is_clear(scenario, scene, context, name, body)


#: How deep [m] an object may start in another body (it rests on the table at about 0).
START_PENETRATION_TOLERANCE = 1e-3


def _check_object_is_clear(scenario: Scenario, scene: RobotScene, context, name: str,
                           body) -> None:
    """Raises InputError if the object's start pose overlaps another body by more than
    START_PENETRATION_TOLERANCE: contact would throw it out at the first step, and the run
    would say nothing of the skills (a position or noise draw next to an obstacle)."""
    scene_graph = scene.scene_graph
    inspector = scene_graph.model_inspector()
    own = set(inspector.GetGeometries(
        scene.plant.GetBodyFrameIdOrThrow(body.index()), Role.kProximity))
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.0):
        if pair.distance >= -START_PENETRATION_TOLERANCE or not ({pair.id_A, pair.id_B} & own):
            continue
        other = pair.id_B if pair.id_A in own else pair.id_A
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
) -> tuple[Simulator, float, SimulationDivergedError | None]:
    """Runs the scenario's simulation to its duration, on ``simulator`` (default a new one
    from :func:`make_simulator`).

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
    """Whether a run's outcome is decided (:class:`StopWhen`), checked every
    STOP_CHECK_PERIOD from the monitor, after every plant step."""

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


def object_height(scene: RobotScene, body: RigidBody) -> HeightAboveTable:
    """An object's lowest point above the table top (of its hull points,
    :func:`~drake_hds.skills.build.hull_points`), as a task coordinate."""
    plant = scene.plant
    return HeightAboveTable(
        plant, name=f"{body.name()}_height", body=body,
        table_top_height=scene.table_top_height,
        p_BQ_B=hull_points(scene.scene_graph, plant, body),
    )


def collect_signals(built: ScenarioDiagram, context) -> dict[str, np.ndarray]:
    """Every logged signal as arrays against time ``t``, plus the target object's pose and
    height.

    Keys: ``t``; ``<skill>.<port>`` (N, K) for every activation dynamics port logged
    (``stimulus_terms`` as (6, N, K)); ``<name>.g/.r/.p/.activation`` (K,) for every MP and
    skill; ``object.pose`` (7, K) the target object's quaternion wxyz and position;
    ``object.height`` (K,) its lowest point above the table; ``hand.velocity`` (3, K) the
    grasp centre's velocity in the world;
    ``plant.state`` (nx, K) the plant's state [q; v] (every model instance, in the plant's
    order); ``actuation`` (11, M) the plant's net actuation at every plant step, at times
    ``actuation.t`` (M,); with a predictor, ``predicted_cost`` (K,) C and
    ``predicted_first_collision_time`` (K,) [s into the horizon, inf: none]; in a scene with
    obstacles, ``obstacle.distance`` (K,) (:func:`obstacle_distances`).
    """
    signals: dict[str, np.ndarray] = {}
    state_log = built.logs["plant.state"].FindLog(context)
    t = state_log.sample_times()
    signals["t"] = t
    for key, sink in built.logs.items():
        if key == "plant.state":
            continue
        if key == "actuation":  # sampled at every plant step, on its own times
            actuation_log = sink.FindLog(context)
            signals["actuation.t"] = actuation_log.sample_times()
            signals["actuation"] = actuation_log.data()
            continue
        data = sink.FindLog(context).data()[:, : len(t)]
        if key.endswith(".signals"):
            name = key.removesuffix(".signals")
            signals[f"{name}.g"], signals[f"{name}.r"], signals[f"{name}.p"] = data
            continue
        if key.endswith(".stimulus_terms"):
            data = data.reshape(6, -1, data.shape[-1])
        elif data.shape[0] == 1 and not key.endswith((".child_activation", ".potential",
                                                      ".stimulus", ".cost_inhibition")):
            data = data[0]
        signals[key] = data
    scene = built.scene
    plant = scene.plant
    x = state_log.data()
    signals["plant.state"] = x
    start = built.target.floating_positions_start()
    signals["object.pose"] = x[start : start + 7]
    height = object_height(scene, built.target)
    work = plant.CreateDefaultContext()
    nq = plant.num_positions()
    heights = np.empty(len(t))
    for k in range(len(t)):
        plant.SetPositions(work, x[:nq, k])
        heights[k] = height.CalcY(plant, work)[0]
    signals["object.height"] = heights
    signals["hand.velocity"] = _hand_velocities(scene, x)
    distance = obstacle_distances(built, x[:nq])
    if distance is not None:
        signals["obstacle.distance"] = distance
    return signals


def _hand_velocities(scene: RobotScene, x: np.ndarray) -> np.ndarray:
    """v_WH (3, K): the grasp centre's velocity in the world at each logged state."""
    plant = scene.plant
    work = plant.CreateDefaultContext()
    velocities = np.empty((3, x.shape[1]))
    for k in range(x.shape[1]):
        plant.SetPositionsAndVelocities(work, x[:, k])
        velocities[:, k] = scene.hand_frame.CalcSpatialVelocityInWorld(work).translational()
    return velocities


def _arm_torque_rows(scene: RobotScene) -> list[int]:
    """The rows of the plant's actuation vector that drive the arm's joints."""
    plant = scene.plant
    arm = {int(j.index()) for j in scene.arm_joints}
    return [plant.get_joint_actuator(i).input_start() for i in plant.GetJointActuatorIndices()
            if int(plant.get_joint_actuator(i).joint().index()) in arm]


#: The predicted cost C above which the summary's ``predicted_cost_rise_time`` counts it as
#: risen.
PREDICTED_COST_RISE = 0.5


#: Model instances whose name starts with this are obstacles (see obstacle_distances).
OBSTACLE_PREFIX = "obstacle"


def obstacle_distances(built: ScenarioDiagram, q: np.ndarray) -> np.ndarray | None:
    """The smallest signed distance [m] between any robot geometry and any obstacle (a model
    instance named ``obstacle*``) at each of the configurations ``q`` (nq, K), from the
    scene's own geometry; None if the scene has no obstacle. <= 0: touching."""
    scene = built.scene
    plant = scene.plant
    obstacles = {
        i for i in range(plant.num_model_instances())
        if plant.GetModelInstanceName(ModelInstanceIndex(i)).startswith(OBSTACLE_PREFIX)
    }
    if not obstacles:
        return None
    robot = {int(scene.arm), int(scene.hand)}
    bodies = [plant.get_body(BodyIndex(b)) for b in range(plant.num_bodies())]
    others = [b for b in bodies if int(b.model_instance()) not in robot | obstacles]
    far = 10.0
    cost = PredictionCost(
        plant, scene.scene_graph, robot_models=[scene.arm, scene.hand], grasped_bodies=others,
        limit_joints=[], collision_margin=far, joint_limit_margin=1.0,
    )
    context = built.diagram.CreateDefaultContext()
    cost.ApplyFilters(scene.scene_graph.GetMyMutableContextFromRoot(context))
    plant_context = plant.GetMyMutableContextFromRoot(context)
    query = scene.scene_graph.get_query_output_port()
    sg_context = scene.scene_graph.GetMyContextFromRoot(context)
    distances = np.empty(q.shape[1])
    for k in range(q.shape[1]):
        plant.SetPositions(plant_context, q[:, k])
        distances[k] = cost.Evaluate(query.Eval(sg_context), q[:, k]).min_distance
    return distances


def fingers_touching(scene: RobotScene, plant_context, body: RigidBody) -> list[str]:
    """The fingers (1, 2, 3) whose links push on ``body`` with at least CONTACT_FORCE."""
    fingers = set()
    for link, f in hand_contact_forces(scene, plant_context, body).items():
        if "finger" in link and np.linalg.norm(f) >= CONTACT_FORCE:
            fingers.add(link.split("finger")[1][0])
    return sorted(fingers)


def grasping_primitives(spec) -> list[str]:
    """The primitives that close the hand on the object: those with a Fingers Close part."""
    from drake_hds.skills.spec import FingersCloseConfig

    return [name for name, mp in spec.primitives.items()
            if any(isinstance(part.primitive, FingersCloseConfig) for part in mp.parts)]


def completed_skill(built: ScenarioDiagram, signals: dict[str, np.ndarray]) -> str | None:
    """The sequence skill under the root that completed (see
    :func:`drake_hds.outputs.metrics.completed_skill`)."""
    spec = built.hierarchy.spec
    children = [c for c in spec.skills[spec.root].children if c in spec.skills]
    return metrics.completed_skill(
        children,
        {c: float(signals[f"{c}.activation"][-1]) for c in children},
        {c: float(signals[f"{c}.g"][-1]) for c in children},
    )


def summarize(
    built: ScenarioDiagram,
    signals: dict[str, np.ndarray],
    context,
    *,
    wall_time: float,
    error: SimulationDivergedError | None = None,
    reference: dict[str, np.ndarray] | None = None,
) -> dict:
    """The run's summary.json (``reference``: the activations of the run without its
    disturbances, for ``reaction_time``, see :func:`reference_activations`).

    The object keys are those of the target object (``built.target``, the skill spec's
    ``target``). Keys: ``scenario`` (name); ``object`` (the target's model name); ``success``
    (no error, the object at least SUCCESS_HEIGHT above the table at the end and touched by at
    least SUCCESS_FINGERS fingers); ``skill`` (the completed
    sequence skill, or null); ``events`` (each skill's and MP's activation switches, on above
    EVENT_ON (0.6) and off below EVENT_OFF (0.4), ``{"on": [t...], "off": [t...]}``);
    ``lift_time`` (when [s] the object was lifted: from then on to the end its lowest point
    stayed more than LIFT_HEIGHT above the table top; null if it is not lifted at the end; an
    object that tips over or bounces is not lifted); ``left_table`` (the first time [s] it was
    more than LEFT_TABLE_DEPTH below the table top, i.e. it fell off the table, or null);
    ``dropped`` (it was lifted above SUCCESS_HEIGHT and came back below LIFT_HEIGHT);
    ``disturbance_time`` (the start of the first disturbance [s], or null; of one that starts
    after an event, when it did); ``disturbance_windows`` (each disturbance's [start, end] as it
    happened; one whose trigger never fired is left out); ``reaction_time`` (from then to the
    first sample at which an activation differs by more than REACTION_CHANGE (0.25) from the
    same run without its disturbances, simulated up to REACTION_WINDOW (2 s) after the
    disturbance; null if nothing changed); ``regrasp_count`` (grasp episodes after the first: on
    events of the primitives with a Fingers Close part, less one); ``reentry_count`` (how often
    a sequence re-entered an earlier stage: on events of a child after a later child of its
    sequence had come on); ``max_torque_jump`` (the largest change of an arm joint torque from
    one control step to the next within SWITCH_WINDOW of an on or off event [N m]);
    ``hand_rms_jerk`` (the RMS jerk of the hand's grasp centre from the activation time on
    [m/s^3]); ``final_object_height`` (its lowest point above the table top at the end [m]);
    ``final_object_position`` (its body frame's world position at the end [m]);
    ``fingers_in_contact`` (the fingers touching it at the end); ``sim_time`` and ``wall_time``
    [s]; ``stopped`` (null, or when and why the scenario's ``stop_when`` ended the run,
    ``{"time", "reason"}``); ``real_time_factor``; with a predictor,
    ``predicted_cost_rise_time`` (when C first exceeded PREDICTED_COST_RISE, or null) and
    ``max_predicted_cost``; in a scene with obstacles, ``robot_obstacle_contact`` (the first
    logged time any robot geometry touches one, or null) and ``min_obstacle_distance`` [m];
    ``error`` (only when the run stopped early).
    """
    t = signals["t"]
    spec = built.hierarchy.spec
    names = [*spec.primitives, *spec.skills]
    activations = {n: signals[f"{n}.activation"] for n in names if f"{n}.activation" in signals}
    events = metrics.activation_events(t, activations)
    sequences = {
        name: skill.children for name, skill in spec.skills.items()
        if skill.aggregation == "sequence"
    }
    disturbances = built.disturbances(context)
    disturbance_time = min(d.start for d in disturbances) if disturbances else None
    height = signals["object.height"]
    # The contact results are those of the step from the last state: none after a divergence.
    fingers = [] if error is not None else fingers_touching(
        built.scene, built.scene.plant.GetMyContextFromRoot(context), built.target
    )
    final_height = float(height[-1])
    sim_time = float(context.get_time())
    success = error is None and final_height >= SUCCESS_HEIGHT and len(fingers) >= SUCCESS_FINGERS
    summary = {
        "scenario": built.scenario.name,
        "object": built.target_name,
        "success": bool(success),
        "skill": completed_skill(built, signals) if error is None else None,
        "events": events,
        "lift_time": metrics.lift_time(t, height),
        "left_table": metrics.left_table_time(t, height),
        "dropped": metrics.dropped(t, height),
        "disturbance_time": disturbance_time,
        "disturbance_windows": [[d.start, d.start + d.duration] for d in disturbances],
        "reaction_time": metrics.reaction_time(t, activations, disturbance_time, reference),
        "regrasp_count": metrics.regrasp_count(events, grasping_primitives(spec)),
        "reentry_count": metrics.reentry_count(events, sequences),
        "max_torque_jump": (
            metrics.max_torque_jump(
                signals["actuation.t"], signals["actuation"][_arm_torque_rows(built.scene)],
                metrics.event_times(events),
            ) if "actuation" in signals else None
        ),
        "hand_rms_jerk": metrics.rms_jerk(
            t, signals["hand.velocity"], start=built.scenario.activation_time
        ),
        "final_object_height": final_height,
        "final_object_position": [float(v) for v in signals["object.pose"][4:, -1]],
        "fingers_in_contact": fingers,
        "sim_time": sim_time,
        "stopped": _stop_reason(built, summary_time=sim_time, error=error,
                                left_table=metrics.left_table_time(t, height)),
        "wall_time": float(wall_time),
        "real_time_factor": sim_time / wall_time if wall_time > 0 else None,
    }
    if "predicted_cost" in signals:
        cost = signals["predicted_cost"]
        above = np.flatnonzero(cost > PREDICTED_COST_RISE)
        summary["predicted_cost_rise_time"] = float(t[above[0]]) if above.size else None
        summary["max_predicted_cost"] = float(cost.max()) if cost.size else 0.0
    if "obstacle.distance" in signals:
        distance = signals["obstacle.distance"]
        touching = np.flatnonzero(distance <= 0.0)
        summary["robot_obstacle_contact"] = float(t[touching[0]]) if touching.size else None
        summary["min_obstacle_distance"] = float(distance.min())
    if error is not None:
        summary["error"] = str(error)
    return summary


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


def _stop_reason(built: ScenarioDiagram, *, summary_time: float,
                 error: SimulationDivergedError | None, left_table: float | None) -> dict | None:
    """``{"time", "reason"}`` of a run that its ``stop_when`` ended before ``duration``."""
    scenario = built.scenario
    h = scenario.plant_config.time_step
    if scenario.stop_when is None or error is not None or summary_time > scenario.duration - h / 2:
        return None
    reason = ("off the table" if left_table is not None and scenario.stop_when.off_table
              else f"held for {scenario.stop_when.lifted_for:g} s")
    return {"time": summary_time, "reason": reason}


def run_scenario(
    scenario: Scenario,
    *,
    out_dir: str | Path,
    meshcat: Meshcat | None = None,
    progress: bool = True,
    wall_timeout: float | None = None,
    figures: bool = True,
) -> dict:
    """Builds, simulates and writes a scenario's results into ``out_dir``.

    Writes ``summary.json``, ``signals.npz`` and, with ``figures`` (the default), the Fig. 5
    style figures (``<skill>.png`` per activation dynamics), with disturbances the Fig. 6
    style ``activations.png``, with a predictor the Fig. 7 style figure
    (``<skill>.predicted_cost.png`` per activation dynamics with w_c != 0), for a sequence
    that re-entered an earlier stage ``<skill>.reentry.png`` (its primitives' prediction
    errors and activations and the object's height), ``diagram.dot``
    and, where Graphviz is installed, ``diagram.svg``; ``replay.html`` with a Meshcat.
    Without ``figures`` (a sweep's trial) only the summary and the signals, from which every
    figure can be drawn later. Bad input raises :class:`InputError` before ``out_dir`` is
    created. The files are written into a staged directory that replaces ``out_dir`` only
    when all are written (:func:`drake_hds._io.staged_directory`): ``out_dir`` holds either
    the whole previous run or the whole new one (Ctrl-C leaves the previous), and files in it
    that no run wrote are kept. If the simulation diverges, what was logged up to then is
    still written, the summary says ``"success": false`` with the error, and the error is
    raised afterwards.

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
    initialize_context(scenario, built.scene, simulator.get_mutable_context())  # the start pose
    with staged_directory(out_dir) as stage:
        if figures and write_diagram_graph(built.diagram, stage / "diagram.dot") is None:
            print(GRAPHVIZ_HINT, file=sys.stderr)
        if meshcat is not None:
            meshcat.StartRecording(frames_per_second=30.0,
                                   set_visualizations_while_recording=True)
        bar = ProgressBar(scenario.duration) if progress else None
        simulator, wall_time, error = simulate(
            built, simulator=simulator, progress=bar.update if bar else None,
            wall_timeout=wall_timeout,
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
                write_figures(built, signals, summary, stage)
        if meshcat is not None:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            html = meshcat.StaticHtml()
            write_atomically(stage / "replay.html", lambda tmp: tmp.write_text(html))
        write_json(stage / "summary.json", summary)
    if error is not None:
        raise error
    return summary


def write_figures(built: ScenarioDiagram, signals: dict[str, np.ndarray], summary: dict,
                  out_dir: Path) -> None:
    """The run's figures (see :func:`run_scenario`) from its signals and summary."""
    from drake_hds._io import write_atomically
    from drake_hds.neural.neuron import STIMULUS_TERM_NAMES
    from drake_hds.outputs.figures import (
        figure_disturbance_response,
        figure_predicted_cost,
        figure_sequence_reentry,
        figure_skill_signals,
    )

    scenario = built.scenario
    for name, skill in built.spec.skills.items():
        children = list(skill.children)
        fig = figure_skill_signals(
            signals["t"],
            names=children,
            goal_distance=np.array([signals[f"{c}.g"] for c in children]),
            stimulus=signals.get(f"{name}.stimulus"),
            potential=signals.get(f"{name}.potential"),
            activation=signals[f"{name}.child_activation"],
            object_height=signals["object.height"],
            title=f"{scenario.name}: {name}",
        )
        write_atomically(out_dir / f"{name}.png", lambda tmp, fig=fig: fig.savefig(tmp, dpi=110))
    if scenario.disturbances:
        spec = built.spec
        fig = figure_disturbance_response(
            signals["t"],
            primitive_activations={n: signals[f"{n}.activation"] for n in spec.primitives},
            skill_activations={n: signals[f"{n}.activation"] for n in spec.skills
                               if n != spec.root},
            disturbance_time=summary["disturbance_time"],
            object_height=signals["object.height"],
            title=f"{scenario.name}: activations",
        )
        write_atomically(out_dir / "activations.png",
                         lambda tmp: fig.savefig(tmp, dpi=110))
    windows = [tuple(w) for w in summary["disturbance_windows"]]
    for name, skill in built.spec.skills.items():
        children = list(skill.children)
        if skill.aggregation != "sequence" or not metrics.reentry_count(
                summary["events"], {name: children}):
            continue
        fig = figure_sequence_reentry(
            signals["t"],
            prediction_errors={c: signals[f"{c}.p"] for c in children},
            activations={c: signals[f"{c}.activation"] for c in children},
            object_height=signals["object.height"],
            disturbance_windows=windows,
            title=f"{scenario.name}: {name} re-enters its sequence",
        )
        write_atomically(out_dir / f"{name}.reentry.png",
                         lambda tmp, fig=fig: fig.savefig(tmp, dpi=110))
    if "predicted_cost" in signals:
        for name, skill in built.spec.skills.items():
            terms = signals.get(f"{name}.stimulus_terms")
            # The ADs: every skill that C inhibits; the tree: the root, whose skills C blocks.
            if (skill.w_c == 0.0) if terms is not None else (name != built.spec.root):
                continue
            fig = figure_predicted_cost(
                signals["t"],
                predicted_cost=signals["predicted_cost"],
                first_collision_time=signals["predicted_first_collision_time"],
                names=list(skill.children),
                activation=signals[f"{name}.child_activation"],
                stimulus_terms=terms,
                term_names=STIMULUS_TERM_NAMES,
                title=f"{scenario.name}: predicted cost and {name}",
            )
            write_atomically(out_dir / f"{name}.predicted_cost.png",
                             lambda tmp, fig=fig: fig.savefig(tmp, dpi=110))
