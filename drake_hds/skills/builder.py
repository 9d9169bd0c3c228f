"""Turns a :class:`~drake_hds.skills.spec.SkillSpec` and a robot scene into Drake systems.

:func:`add_skill_hierarchy` adds, into a builder that already holds the scene's plant:

- per primitive part: a task coordinate system (``"<mp>.<part>.task_coordinate"``), its
  ``[y; ydot]`` multiplexer and the movement primitive (``"<mp>.<part>"``);
- per primitive with several parts: a :class:`PrimitiveSignals` (``"<mp>.signals"``) that
  reports g = max, r = min, p = max over the parts;
- per skill: its :class:`~drake_hds.neural.ActivationDynamics` (named after the skill), a
  demultiplexer of its ``child_activation`` (``"<skill>.child_activations"``; of its
  ``gated_child_activation`` for a skill with ``gate_children``) and three
  multiplexers that gather its children's g, r, p (``"<skill>.child_goal_distances"``, ...);
- per child listed by several skills: an :class:`ActivationOr` (``"<child>.activation_or"``),
  a = 1 - prod_k (1 - a_k);
- one :class:`BodySituation` (``"situation"``) for the responsibility models, one
  :class:`~drake_hds.primitives.GraspForceSensor` when a Fingers Close primitive needs it, and
  the task-space controller (``"task_space_controller"``, paper Eq. 2) with one task per part:
  parts that share a coordinate (Pre-Grasp and Grasp on the hand position in the book frame)
  blend in its weighted least squares by their activations.

The root skill's ``activation`` input is left unconnected: the caller drives it (the only
time-based input of a run). Nothing here schedules an activation by time or by state logic;
everything that switches is the activation dynamics.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import Frame, Joint, ModelInstanceIndex, RigidBody
from pydrake.systems.framework import DiagramBuilder, InputPort, LeafSystem, OutputPort
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from drake_hds.control import (
    AddTaskSpaceController,
    TaskSpaceControllerConfig,
    TaskSpaceInverseDynamics,
)
from drake_hds.errors import InputError
from drake_hds.neural import ActivationDynamics
from drake_hds.primitives import (
    DmpConfig,
    DmpPrimitive,
    FingersClosePrimitive,
    FingersOpenPrimitive,
    GraspForceSensor,
    LinearAttractorConfig,
    LinearAttractorPrimitive,
    MovementPrimitive,
    OrientationAttractorConfig,
    OrientationAttractorPrimitive,
    connect_task_state,
)
from drake_hds.primitives import task_coordinates as tc
from drake_hds.primitives.movement_primitive import activation_or
from drake_hds.primitives.task_coordinates import TaskCoordinate, TaskCoordinateSystem
from drake_hds.robot import HAND_COUPLINGS, RobotScene
from drake_hds.skills.spec import (
    FingersCloseConfig,
    FingersOpenConfig,
    HeightAbove,
    JointPositions,
    PrimitivePart,
    RelativeOrientation,
    RelativePosition,
    SkillSpec,
    validate_skill_spec,
)


def _pose_in_q(body: RigidBody) -> bool:
    """Whether the body's world pose is its floating joint's quaternion and translation."""
    return body.is_floating_base_body() and body.has_quaternion_dofs()


class BodySituation(LeafSystem):
    """The situation vectors that responsibility models read: poses of named bodies.

    .. pydrake_system::

        name: BodySituation
        input_ports:
        - plant_state
        output_ports:
        - <model>::<body>.position
        - <model>::<body>.up_axis

    It reads the simulator's ground truth (the plant state), and so stands in for perception
    (an object tracker, for instance). ``plant_state`` is the plant's [q; v]. Per body,
    ``position`` (3, m) is the body frame's origin in the world and ``up_axis`` (3) its z axis
    in the world: (0, 0, 1) for a book standing upright, horizontal when it lies flat. Only the
    signals asked for are declared. A floating body's signals come from its quaternion and
    translation in q directly; any other body's from the plant's kinematics on a scratch
    context.
    """

    def __init__(self, plant, signals: list[tuple[RigidBody, str]]):
        super().__init__()
        self.set_name("situation")
        self._plant = plant
        # A scratch context for bodies whose pose is not in q directly (not floating).
        self._scratch = (
            plant.CreateDefaultContext()
            if any(not _pose_in_q(body) for body, _ in signals) else None
        )
        nx = plant.num_positions() + plant.num_velocities()
        self._plant_state = self.DeclareVectorInputPort(name="plant_state", size=nx)
        tickets = {self._plant_state.ticket()}
        self._outputs: dict[tuple[int, str], OutputPort] = {}
        for body, signal in signals:
            key = (int(body.index()), signal)
            if key in self._outputs:
                continue
            name = f"{plant.GetModelInstanceName(body.model_instance())}::{body.name()}"
            self._outputs[key] = self.DeclareVectorOutputPort(
                name=f"{name}.{signal}",
                size=3,
                calc=functools.partial(self._calc, body, signal),
                prerequisites_of_calc=tickets,
            )

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_signal_output_port(self, body: RigidBody, signal: str) -> OutputPort:
        """The output port of ``signal`` ("position" or "up_axis") of ``body``."""
        return self._outputs[(int(body.index()), signal)]

    def _calc(self, body, signal, context, output) -> None:
        x = self._plant_state.Eval(context)
        if _pose_in_q(body):
            i = body.floating_positions_start()
            if signal == "position":
                output.SetFromVector(x[i + 4 : i + 7])
                return
            w, qx, qy, qz = x[i : i + 4]
            n2 = w * w + qx * qx + qy * qy + qz * qz
            # Third column of the rotation matrix of the (possibly unnormalised) quaternion.
            output.SetFromVector(
                np.array([2 * (qx * qz + w * qy), 2 * (qy * qz - w * qx),
                          w * w - qx * qx - qy * qy + qz * qz]) / n2
            )
            return
        self._plant.SetPositionsAndVelocities(self._scratch, x)
        X_WB = self._plant.EvalBodyPoseInWorld(self._scratch, body)
        output.SetFromVector(
            X_WB.translation() if signal == "position" else X_WB.rotation().matrix()[:, 2]
        )


class PrimitiveSignals(LeafSystem):
    """Combines the parts of one primitive into the g, r, p its parents see.

    .. pydrake_system::

        name: PrimitiveSignals
        input_ports:
        - <part>.goal_distance
        - <part>.responsibility
        - <part>.prediction_error
        output_ports:
        - goal_distance
        - responsibility
        - prediction_error

    g = max over the parts (the primitive is at its goal when every part is), r = min (it is
    responsible only where every part is), p = max (any part off its prediction). All ports
    have size 1; each output depends on its own kind of input only.
    """

    def __init__(self, *, name: str, parts: list[str]):
        super().__init__()
        if not parts:
            raise ValueError("PrimitiveSignals.parts: expected at least one part")
        self.set_name(f"{name}.signals")
        self._inputs = {}
        self._outputs = {}
        for kind, reduce in (
            ("goal_distance", max),
            ("responsibility", min),
            ("prediction_error", max),
        ):
            ports = [self.DeclareVectorInputPort(f"{part}.{kind}", 1) for part in parts]
            self._inputs[kind] = ports

            def calc(context, output, ports=ports, reduce=reduce):
                output.SetAtIndex(0, reduce(float(p.Eval(context)[0]) for p in ports))

            self._outputs[kind] = self.DeclareVectorOutputPort(
                kind, 1, calc, prerequisites_of_calc={p.ticket() for p in ports}
            )

    def get_part_input_port(self, part_index: int, kind: str) -> InputPort:
        return self._inputs[kind][part_index]

    def get_signal_output_port(self, kind: str) -> OutputPort:
        return self._outputs[kind]


class ActivationOr(LeafSystem):
    """Combines the activations that several parents give one child: a = 1 - prod_k (1 - a_k).

    .. pydrake_system::

        name: ActivationOr
        input_ports:
        - <parent>.activation
        output_ports:
        - activation

    The probabilistic OR of activations in [0, 1] (inputs are clipped to it): equal to a_k when
    every other parent gives 0, monotone in each a_k, and 1 when one parent gives 1.
    """

    def __init__(self, *, name: str, parents: list[str]):
        super().__init__()
        if not parents:
            raise ValueError("ActivationOr.parents: expected at least one parent")
        self.set_name(f"{name}.activation_or")
        self._inputs = [self.DeclareVectorInputPort(f"{p}.activation", 1) for p in parents]
        self._activation = self.DeclareVectorOutputPort(
            "activation", 1, self._calc, prerequisites_of_calc={p.ticket() for p in self._inputs}
        )

    def get_parent_input_port(self, k: int) -> InputPort:
        return self._inputs[k]

    def get_activation_output_port(self) -> OutputPort:
        return self._activation

    def _calc(self, context, output) -> None:
        output.SetAtIndex(
            0, float(activation_or([float(p.Eval(context)[0]) for p in self._inputs]))
        )


@dataclass(frozen=True)
class SkillHierarchy:
    """What :func:`add_skill_hierarchy` added.

    Attributes:
        spec: the spec it was built from.
        scene: the robot scene.
        controller: the task-space controller (one task per primitive part).
        activation_dynamics: skill name -> its AD system.
        primitives: primitive name -> its part systems, in the order of its parts.
        signals: child name (primitive or skill) -> its (g, r, p) output ports as its parents
            see them (combined over the parts for a primitive; the AD's own outputs for a
            skill).
        activation: primitive or skill name -> the activation applied to it (after combining
            its parents'); for the root, the output of whatever the caller connects is not
            known here, so the root is absent.
        root_activation_input: the root AD's ``activation`` input, left unconnected.
        situation: the :class:`BodySituation` system.
        task_coordinates: part system name -> its task coordinate.
    """

    spec: SkillSpec
    scene: RobotScene
    controller: TaskSpaceInverseDynamics
    activation_dynamics: dict[str, ActivationDynamics]
    primitives: dict[str, list[MovementPrimitive]]
    signals: dict[str, tuple[OutputPort, OutputPort, OutputPort]]
    activation: dict[str, OutputPort]
    root_activation_input: InputPort
    situation: BodySituation
    task_coordinates: dict[str, TaskCoordinate]


def _scoped_names(plant, kind: str, model: str) -> list[str]:
    """'<model>::<name>' of every frame, body or joint of one model instance of the plant."""
    instance = plant.GetModelInstanceByName(model)
    if kind == "frame":
        items = [plant.get_frame(i) for i in plant.GetFrameIndices(instance)]
    elif kind == "body":
        items = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
    else:
        items = [plant.get_joint(i) for i in plant.GetJointIndices(instance)]
    return sorted({f"{model}::{item.name()}" for item in items})


def find_in_plant(plant, name: str, kind: str, where: str):
    """The frame, body or joint (``kind``) named ``'<model>::<name>'`` in ``plant``.

    Raises:
        InputError: "<where>: unknown <kind> ..., expected one of [...]" listing the model's
            frames (bodies, joints), or the plant's models if the model is unknown.
    """
    model, sep, item = str(name).partition("::")
    if not sep or not model or not item:
        raise InputError(f"{where}: expected a {kind} named '<model>::<{kind}>', got {name!r}")
    if not plant.HasModelInstanceNamed(model):
        models = sorted(_model_names(plant))
        raise InputError(f"{where}: unknown model {model!r} in {name!r}, expected one of {models}")
    instance = plant.GetModelInstanceByName(model)
    has, get = {
        "frame": (plant.HasFrameNamed, plant.GetFrameByName),
        "body": (plant.HasBodyNamed, plant.GetBodyByName),
        "joint": (plant.HasJointNamed, plant.GetJointByName),
    }[kind]
    if not has(item, instance):
        raise InputError(
            f"{where}: unknown {kind} {name!r}, expected one of "
            f"{_scoped_names(plant, kind, model)}"
        )
    return get(item, instance)


def _model_names(plant) -> list[str]:
    return [
        plant.GetModelInstanceName(ModelInstanceIndex(i))
        for i in range(plant.num_model_instances())
    ]


def box_corners(scene_graph, plant, body: RigidBody) -> np.ndarray:
    """(8k, 3) corners p_BQ_B of the body's box collision geometries, in the body frame B.

    Raises:
        ValueError: the body has no box collision geometry.
    """
    inspector = scene_graph.model_inspector()
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = []
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(geometry_id)
        if isinstance(shape, Box):
            X_BG = inspector.GetPoseInFrame(geometry_id)
            half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
            corners.extend(X_BG @ (sign * half) for sign in signs)
    if not corners:
        raise ValueError(f"body '{body.name()}' has no box collision geometry")
    return np.array(corners)


def make_coordinate(
    scene: RobotScene, name: str, part: PrimitivePart, where: str
) -> TaskCoordinate:
    plant = scene.plant
    c = part.coordinate
    key = f"{where}.coordinate"
    if isinstance(c, JointPositions):
        joints: list[Joint] = [
            find_in_plant(plant, j, "joint", f"{key}.joints[{k}]") for k, j in enumerate(c.joints)
        ]
        actuated = {j.index() for j in scene.hand_actuated_joints}
        for k, joint in enumerate(joints):
            if joint.index() not in actuated:
                raise InputError(
                    f"{key}.joints[{k}]: expected an actuated hand joint "
                    f"{[f'hand::{j.name()}' for j in scene.hand_actuated_joints]}, got "
                    f"{c.joints[k]!r}"
                )
        return tc.JointPositions(plant, name=name, joints=joints)
    frame: Frame = find_in_plant(plant, c.frame, "frame", f"{key}.frame")
    if isinstance(c, HeightAbove):
        surface = find_in_plant(plant, c.surface, "frame", f"{key}.surface")
        return tc.HeightAboveSurface(
            plant, name=name, frame_S=surface, frame_B=frame, p_BQ_B=c.p_FQ_F
        )
    relative_to: Frame = find_in_plant(plant, c.relative_to, "frame", f"{key}.relative_to")
    facing = find_in_plant(plant, c.facing, "frame", f"{key}.facing") if c.facing else None

    def corners(field: str) -> np.ndarray:
        """The corners of relative_to's body's boxes, in relative_to."""
        try:
            p_BP = box_corners(scene.scene_graph, plant, relative_to.body())
        except ValueError as e:
            raise InputError(f"{key}.{field}: {e}") from None
        return (relative_to.GetFixedPoseInBodyFrame().inverse() @ p_BP.T).T

    if isinstance(c, RelativePosition):
        if c.axes == "frame":
            return tc.RelativePosition(
                plant, name=name, frame_A=relative_to, frame_B=frame, p_BQ_B=c.p_FQ_F
            )
        points = [[0.0, 0.0, 0.0]]
        if c.origin == "top" or c.axes == "across":
            points = corners("origin" if c.origin == "top" else "axes")
        return tc.PositionInHeadingFrame(
            plant, name=name, frame_A=relative_to, frame_B=frame, p_BQ_B=c.p_FQ_F,
            axes=c.axes, p_AP_A=points, frame_F=facing, origin_on_top=c.origin == "top",
        )
    if isinstance(c, RelativeOrientation):
        R_AR = RotationMatrix(RollPitchYaw(np.radians(np.asarray(c.reference_rpy_deg, float))))
        if c.axes in ("heading", "across"):
            return tc.OrientationInHeadingFrame(
                plant, name=name, frame_A=relative_to, frame_B=frame, R_AhR=R_AR, axes=c.axes,
                p_AP_A=corners("axes") if c.axes == "across" else [[0.0, 0.0, 0.0]],
                frame_F=facing,
            )
        return tc.OrientationInReference(
            plant, name=name, frame_A=relative_to, frame_B=frame, R_AR=R_AR
        )
    raise InputError(f"{key}: unsupported coordinate {c!r}")  # pragma: no cover


def _coordinate_system(
    builder: DiagramBuilder,
    plant,
    coordinate: TaskCoordinate,
    *,
    kind: str,
    shared: dict[object, TaskCoordinateSystem],
) -> TaskCoordinateSystem:
    """The TaskCoordinateSystem of ``coordinate``: an existing one for an equivalent
    coordinate (same EquivalenceKey), else a new one wired to the plant state and named
    ``kind`` (``kind#2``, ... for further coordinates of the same kind)."""
    key = coordinate.EquivalenceKey()
    if key is not None and key in shared:
        return shared[key]
    system = builder.AddSystem(TaskCoordinateSystem(plant, coordinate))
    same_kind = sum(1 for s in shared.values() if s.get_name().split("#")[0] == kind)
    system.set_name(kind if same_kind == 0 else f"{kind}#{same_kind + 1}")
    builder.Connect(plant.get_state_output_port(), system.get_plant_state_input_port())
    shared[key if key is not None else object()] = system
    return system


def make_primitive(name: str, part: PrimitivePart) -> MovementPrimitive:
    config = dataclasses.replace(part.primitive, name=name)
    if isinstance(config, FingersCloseConfig):
        return FingersClosePrimitive(config)
    if isinstance(config, FingersOpenConfig):
        return FingersOpenPrimitive(config)
    if isinstance(config, OrientationAttractorConfig):
        return OrientationAttractorPrimitive(config)
    if isinstance(config, DmpConfig):
        return DmpPrimitive(config)
    if isinstance(config, LinearAttractorConfig):
        return LinearAttractorPrimitive(config)
    raise ValueError(f"{name}: unsupported primitive config {config!r}")  # pragma: no cover


def _named_bodies(spec: SkillSpec, plant):
    """The bodies that situations and grasp forces name, keyed by (primitive, part index),
    checked before anything is added."""
    where = spec.source or "<skill spec>"
    situation_bodies: dict[tuple[str, int], RigidBody] = {}
    grasped: dict[tuple[str, int], RigidBody] = {}
    for mp_name, mp_spec in spec.primitives.items():
        for k, part in enumerate(mp_spec.parts):
            key = f"{where}: primitives.{mp_name}.parts[{k}]"
            if part.situation is not None:
                situation_bodies[(mp_name, k)] = find_in_plant(
                    plant, part.situation.body, "body", f"{key}.situation.body"
                )
            if isinstance(part.primitive, FingersCloseConfig):
                grasped[(mp_name, k)] = find_in_plant(
                    plant, part.primitive.grasped_body, "body", f"{key}.primitive.grasped_body"
                )
    return situation_bodies, grasped


def _situation_system(spec: SkillSpec, plant, situation_bodies) -> BodySituation:
    return BodySituation(plant, [
        (body, spec.primitives[mp].parts[k].situation.signal)
        for (mp, k), body in situation_bodies.items()
    ])


def _add_grasp_force_sensors(
    builder: DiagramBuilder, scene: RobotScene, grasped: dict[tuple[str, int], RigidBody]
) -> dict[int, GraspForceSensor]:
    """One GraspForceSensor per grasped body (keyed by body index); not yet connected."""
    plant = scene.plant
    fingers = [
        plant.get_body(b)
        for b in plant.GetBodyIndices(scene.hand)
        if plant.get_body(b).name().startswith("bh_finger")
    ]
    sensors: dict[int, GraspForceSensor] = {}
    for body in grasped.values():
        if int(body.index()) not in sensors:
            sensors[int(body.index())] = builder.AddSystem(
                GraspForceSensor(plant, finger_bodies=fingers, object_body=body)
            )
    return sensors


def part_name(mp_name: str, mp_spec, part: PrimitivePart) -> str:
    """The system and task name of a primitive's part: the primitive's own name when it has
    one part, else ``<primitive>.<part>``."""
    return mp_name if len(mp_spec.parts) == 1 else f"{mp_name}.{part.name}"


def hand_couplings(scene: RobotScene) -> list[tuple[Joint, Joint, float]]:
    """(follower, leader, ratio) of the hand joints that the plant couples."""
    plant = scene.plant
    return [
        (plant.GetJointByName(f, scene.hand), plant.GetJointByName(leader, scene.hand), ratio)
        for f, (leader, ratio) in HAND_COUPLINGS.items()
    ]


def controller_config_of(
    spec: SkillSpec, controller_config: TaskSpaceControllerConfig | None
) -> TaskSpaceControllerConfig:
    """The caller's controller config with the spec's per-part task gains (the caller's
    ``task_gains`` take precedence)."""
    config = controller_config or TaskSpaceControllerConfig()
    gains = dict(config.task_gains)
    for mp_name, mp_spec in spec.primitives.items():
        for part in mp_spec.parts:
            name = part_name(mp_name, mp_spec, part)
            if part.task_gain > 0.0 and name not in gains:
                gains[name] = float(part.task_gain)
    return dataclasses.replace(config, task_gains=gains)


def add_skill_hierarchy(
    builder: DiagramBuilder,
    *,
    spec: SkillSpec,
    scene: RobotScene,
    controller_config: TaskSpaceControllerConfig | None = None,
) -> SkillHierarchy:
    """Adds the task coordinates, primitives, activation dynamics, combiners and the
    controller of ``spec`` to ``builder``, in which ``scene`` (add_robot_scene) already is.

    Returns:
        The :class:`SkillHierarchy` handles; connect a source to its
        ``root_activation_input``.

    Raises:
        InputError: the spec is invalid, or names a joint the scene does not have.
        ValueError: ``controller_config`` is invalid.
    """
    validate_skill_spec(spec)
    where = spec.source or "<skill spec>"
    plant = scene.plant
    situation_bodies, grasped = _named_bodies(spec, plant)
    situation = builder.AddSystem(_situation_system(spec, plant, situation_bodies))
    builder.Connect(plant.get_state_output_port(), situation.get_plant_state_input_port())
    grasp_force = _add_grasp_force_sensors(builder, scene, grasped)
    for sensor in grasp_force.values():
        builder.Connect(
            plant.get_contact_results_output_port(), sensor.get_contact_results_input_port()
        )

    # Primitives: one task coordinate and one MP system per part; parts on equivalent
    # coordinates (Pre-Grasp and Grasp on the hand position in the book frame) read one
    # coordinate system, named after its kind like the task-coordinate boxes of Fig. 3.
    coordinate_systems: dict[object, TaskCoordinateSystem] = {}
    coordinates: dict[str, TaskCoordinate] = {}
    primitives: dict[str, list[MovementPrimitive]] = {}
    signals: dict[str, tuple[OutputPort, OutputPort, OutputPort]] = {}
    task_commands: dict[str, tuple[OutputPort, OutputPort]] = {}
    for mp_name, mp_spec in spec.primitives.items():
        systems = []
        single = len(mp_spec.parts) == 1
        for k, part in enumerate(mp_spec.parts):
            name = mp_name if single else f"{mp_name}.{part.name}"
            key = f"{where}: primitives.{mp_name}.parts[{k}]"
            coordinate = make_coordinate(scene, name, part, key)
            coordinate_system = _coordinate_system(
                builder, plant, coordinate, kind=type(part.coordinate).__name__,
                shared=coordinate_systems,
            )
            mp = builder.AddSystem(make_primitive(name, part))
            connect_task_state(
                builder,
                y=coordinate_system.get_y_output_port(),
                ydot=coordinate_system.get_ydot_output_port(),
                primitive=mp,
            )
            if mp.get_situation_input_port() is not None:
                source = situation.get_signal_output_port(
                    situation_bodies[(mp_name, k)], part.situation.signal
                )
                if source.size() != mp.get_situation_input_port().size():
                    raise InputError(
                        f"{key}.primitive.responsibility: expected a model of dimension "
                        f"{source.size()} (the size of the situation's "
                        f"{part.situation.signal}), got {mp.get_situation_input_port().size()}"
                    )
                builder.Connect(source, mp.get_situation_input_port())
            if isinstance(mp, FingersClosePrimitive):
                sensor = grasp_force[int(grasped[(mp_name, k)].index())]
                for sensed in mp.extra_input_names():  # grasp_force (and held_load)
                    builder.Connect(
                        sensor.GetOutputPort(sensed), mp.get_extra_input_port(sensed)
                    )
            coordinates[name] = coordinate
            task_commands[name] = (
                mp.get_task_command_output_port(),
                mp.get_command_weight_output_port(),
            )
            systems.append(mp)
        primitives[mp_name] = systems
        if single:
            mp = systems[0]
            signals[mp_name] = (
                mp.get_goal_distance_output_port(),
                mp.get_responsibility_output_port(),
                mp.get_prediction_error_output_port(),
            )
        else:
            combined = builder.AddSystem(
                PrimitiveSignals(name=mp_name, parts=[p.name for p in mp_spec.parts])
            )
            for k, mp in enumerate(systems):
                for kind, port in (
                    ("goal_distance", mp.get_goal_distance_output_port()),
                    ("responsibility", mp.get_responsibility_output_port()),
                    ("prediction_error", mp.get_prediction_error_output_port()),
                ):
                    builder.Connect(port, combined.get_part_input_port(k, kind))
            signals[mp_name] = tuple(
                combined.get_signal_output_port(kind)
                for kind in ("goal_distance", "responsibility", "prediction_error")
            )

    # Skills: one AD each; its children's g, r, p gathered by multiplexers.
    ads: dict[str, ActivationDynamics] = {}
    for skill_name, entry in spec.skills.items():
        ad = builder.AddSystem(ActivationDynamics(entry))
        ad.set_name(skill_name)
        ads[skill_name] = ad
        signals[skill_name] = (
            ad.GetOutputPort("goal_distance"),
            ad.GetOutputPort("responsibility"),
            ad.GetOutputPort("prediction_error"),
        )
    child_activation: dict[str, list[OutputPort]] = {}
    parents_of: dict[str, list[str]] = {}
    for skill_name, entry in spec.skills.items():
        ad = ads[skill_name]
        n = len(entry.children)
        demux = builder.AddSystem(Demultiplexer(n, 1))
        demux.set_name(f"{skill_name}.child_activations")
        # What the children get: f(u_i), or a_AD f(u_i) for a skill that gates them.
        to_children = "gated_child_activation" if entry.gate_children else "child_activation"
        builder.Connect(ad.GetOutputPort(to_children), demux.get_input_port(0))
        for kind, k, sink in (
            ("goal_distances", 0, ad.get_child_goal_distance_input_port()),
            ("responsibilities", 1, ad.get_child_responsibility_input_port()),
            ("prediction_errors", 2, ad.get_child_prediction_error_input_port()),
        ):
            mux = builder.AddSystem(Multiplexer(n))
            mux.set_name(f"{skill_name}.child_{kind}")
            for i, child in enumerate(entry.children):
                builder.Connect(signals[child][k], mux.get_input_port(i))
            builder.Connect(mux.get_output_port(0), sink)
        for i, child in enumerate(entry.children):
            child_activation.setdefault(child, []).append(demux.get_output_port(i))
            parents_of.setdefault(child, []).append(skill_name)

    # Activations: each child gets its parents' activations (combined by an OR if several).
    activation: dict[str, OutputPort] = {}
    for child, ports in child_activation.items():
        if len(ports) == 1:
            activation[child] = ports[0]
            continue
        combiner = builder.AddSystem(ActivationOr(name=child, parents=parents_of[child]))
        for k, port in enumerate(ports):
            builder.Connect(port, combiner.get_parent_input_port(k))
        activation[child] = combiner.get_activation_output_port()
    for child, port in activation.items():
        if child in ads:
            builder.Connect(port, ads[child].get_activation_input_port())
        else:
            for mp in primitives[child]:
                builder.Connect(port, mp.get_activation_input_port())

    couplings = hand_couplings(scene)
    config = controller_config_of(spec, controller_config)
    controller = AddTaskSpaceController(
        builder,
        plant=plant,
        arm_joints=scene.arm_joints,
        hand_joints=scene.hand_actuated_joints,
        couplings=couplings,
        tasks=list(coordinates.values()),
        config=config,
        task_commands=task_commands,
    )
    return SkillHierarchy(
        spec=spec,
        scene=scene,
        controller=controller,
        activation_dynamics=ads,
        primitives=primitives,
        signals=signals,
        activation=activation,
        root_activation_input=ads[spec.root].get_activation_input_port(),
        situation=situation,
        task_coordinates=coordinates,
    )


__all__ = [
    "ActivationOr",
    "BodySituation",
    "PrimitiveSignals",
    "SkillHierarchy",
    "add_skill_hierarchy",
    "box_corners",
    "find_in_plant",
]
