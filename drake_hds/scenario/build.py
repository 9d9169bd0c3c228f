"""A scenario's one Diagram: the robot scene, the skill hierarchy (the one build of
:mod:`drake_hds.skills.build`), the root activation, the predictor, the disturbances and the
signal loggers (:func:`build_scenario_diagram`, :class:`ScenarioDiagram`).
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from drake_hds.control import TaskSpaceControllerConfig
from drake_hds.disturbances import (
    DisturbanceTrigger,
    FrictionChange,
    FrictionChanges,
    Push,
    PushDisturbances,
    on_body,
    resolve_disturbances,
    trigger_names,
)
from drake_hds.errors import InputError
from drake_hds.prediction import AddPredictor, Predictor
from drake_hds.robot import RobotScene, add_robot_scene
from drake_hds.scenario.config import Scenario, ensure_valid, load_scenario_spec
from drake_hds.skills import SkillHierarchyDiagram, add_skill_hierarchy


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
    ensure_valid(scenario)
    spec = load_scenario_spec(scenario)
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
        grasp = f"{target_name}::{target.name()}.grasp"
        if sub.HasOutputPort(grasp):
            log("object.grasp", sub.GetOutputPort(grasp))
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
    return spec_target(load_scenario_spec(scenario), scene)


def scenario_disturbances(scenario: Scenario, kind: type, target: RigidBody
                          ) -> dict[str, object]:
    """The scenario's disturbances of one kind (:class:`Push` or :class:`FrictionChange`),
    keyed by their place in the file (``"disturbances[k]"``), in order; one that names no
    body acts on ``target``."""
    return {f"disturbances[{k}]": on_body(d, target) for k, d in enumerate(scenario.disturbances)
            if isinstance(d, kind)}
