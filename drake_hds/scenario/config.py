"""The scenario's schema and its files: :class:`Scenario`, :class:`ObjectStart`,
:class:`StopWhen`, their validation, and the lookup of the shipped scenarios.

A scenario is a YAML file in ``diagrams/scenarios/`` loaded into :class:`Scenario` with
``yaml_load_typed`` (:func:`load_scenario`); ``--set dotted.key=value`` overrides are layered
on top (:func:`override_scenario`), those starting with ``spec.`` onto the skill spec. A
scenario is validated once on its way to a build: :func:`load_scenario` checks what it loads,
and the build calls :func:`ensure_valid`, which checks only a scenario not validated as it is.
"""

import dataclasses
import math
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_hds._yaml import apply_overrides, load_typed
from drake_hds.control import TaskSpaceControllerConfig
from drake_hds.coordination import COORDINATORS, BehaviourTreeConfig
from drake_hds.disturbances import FrictionChange, Push
from drake_hds.errors import InputError
from drake_hds.paths import SCENARIOS_DIR, find_skill_spec
from drake_hds.prediction import PredictorConfig
from drake_hds.robot import POSTURES, default_plant_config
from drake_hds.skills import SkillSpec, load_skill_spec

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


def _validate_nested(config, key: str, where: str) -> None:
    """Runs a nested config's ``validate()`` and raises its ValueError ("<Type>.<field>: ...")
    as an InputError naming the scenario key instead ("<where>: <key>.<field>: ...")."""
    try:
        config.validate()
    except ValueError as e:
        message = str(e).removeprefix(f"{type(config).__name__}.")
        raise InputError(f"{where}: {key}.{message}") from None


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
        spec_fragments: spec fragments (``skills:`` and/or ``primitives:`` entries, as
            ``drake-hds compile`` and ``drake-hds learn`` write them) merged over the skill
            spec in order, before ``spec_overrides`` (:func:`drake_hds.skills.merge_fragment`).
            A relative path in a scenario file is read from the file's directory; one given
            with ``--set`` (or ``simulate --fragment``) from the current directory.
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
    spec_fragments: list[str] = field(default_factory=list)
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
        A scenario that passes is remembered as it is (:func:`ensure_valid`).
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
        _validate_nested(self.predictor, "predictor", where)
        if self.coordinator not in COORDINATORS:
            fail("coordinator", f"one of {list(COORDINATORS)}", self.coordinator)
        _validate_nested(self.behaviour_tree, "behaviour_tree", where)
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
        _validate_nested(self.controller, "controller", where)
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
        # What passed, for ensure_valid: the repr names every field, nested configs included.
        self.__dict__[_VALID_AS] = repr(self)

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


#: The attribute under which a scenario that passed Scenario.validate keeps its repr.
_VALID_AS = "_valid_as"


def ensure_valid(scenario: Scenario) -> None:
    """Validates ``scenario`` (:meth:`Scenario.validate`) unless it passed as it is now.

    The one check between a scenario and its build: :func:`load_scenario` validates what it
    loads (its errors name the file), and the build and the run call this, which validates
    a scenario made in code, or changed since it was loaded (``dataclasses.replace`` or a
    field set, nested configs included), and passes over one that was loaded as it is.
    """
    if scenario.__dict__.get(_VALID_AS) != repr(scenario):
        scenario.validate()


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
    if scenario.spec_fragments:
        # The file's own fragments are read from its directory, as its author wrote them.
        scenario = dataclasses.replace(scenario, spec_fragments=[
            str(Path(f) if Path(f).is_absolute() else path.parent / f)
            for f in scenario.spec_fragments])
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
            if text.startswith("spec_fragments"):
                # Read from the working directory now, wherever the run is built (a sweep's
                # workers).
                result = dataclasses.replace(result, spec_fragments=[
                    str(Path(f).absolute()) for f in result.spec_fragments])
                try:
                    load_scenario_spec(result)
                except InputError as e:
                    raise InputError(f"{key} {text}: {e}") from None
            continue
        spec_overrides = [*result.spec_overrides, text.removeprefix(SPEC_OVERRIDE_PREFIX)]
        load_skill_spec(resolve_skill_spec(result), spec_overrides, result.spec_fragments)
        result = dataclasses.replace(result, spec_overrides=spec_overrides)
    return result


def load_scenario_spec(scenario: Scenario) -> SkillSpec:
    """The scenario's skill spec: its file, its ``spec_fragments`` merged over it, then its
    ``spec_overrides`` (:func:`drake_hds.skills.load_skill_spec`).

    Raises:
        InputError: naming the spec file, fragment or override, the key and what was
            expected.
    """
    return load_skill_spec(resolve_skill_spec(scenario), scenario.spec_overrides,
                           scenario.spec_fragments)


def resolve_skill_spec(scenario: Scenario) -> Path:
    """The skill spec file of ``scenario``: a path, or a file name in ``diagrams/``."""
    return find_skill_spec(scenario.skill_spec, key="scenario: skill_spec")
