"""Turns a :class:`~drake_hds.skills.spec.SkillSpec` and a robot scene into Drake systems.

:func:`add_skill_hierarchy` adds, into a builder that already holds the scene's plant:

- per primitive part: a task coordinate system (``"<mp>.<part>.task_coordinate"``), its
  ``[y; ydot]`` multiplexer and the movement primitive (``"<mp>.<part>"``);
- per primitive with several parts: a :class:`PrimitiveSignals` (``"<mp>.signals"``) that
  reports g = max, r = min, p = max over the parts;
- per skill: its :class:`~drake_hds.neural.ActivationDynamics` (named after the skill), a
  demultiplexer of its ``child_activation`` (``"<skill>.child_activations"``) and three
  multiplexers that gather its children's g, r, p (``"<skill>.child_goal_distances"``, ...);
- per child listed by several skills: an :class:`ActivationOr` (``"<child>.activation_or"``),
  a = 1 - prod_k (1 - a_k);
- one :class:`BookSituation` (``"situation"``) for the responsibility models, one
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
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix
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
from drake_hds.primitives.task_coordinates import (
    HeightAboveTable,
    JointPositions,
    RelativeOrientation,
    RelativePosition,
    TaskCoordinate,
    TaskCoordinateSystem,
)
from drake_hds.robot import HAND_COUPLINGS, RobotScene
from drake_hds.robot._scene import TABLE_TOP_FRAME_NAME
from drake_hds.skills.spec import (
    FingerJoints,
    FingersCloseConfig,
    FingersOpenConfig,
    HandHeightAboveTable,
    HandOrientationInBook,
    HandOrientationInTable,
    HandPositionInBook,
    HandPositionInTable,
    PrimitivePart,
    SkillSpec,
    validate_skill_spec,
)


class OrientationInReference(TaskCoordinate):
    """A :class:`RelativeOrientation` of frame B measured in a reference frame R fixed to A.

    y = quaternion (w, x, y, z) of R_RB = R_RA R_AB with w >= 0 (4), ydot = w_AB_R = R_RA w_AB_A
    (3), J = R_RA J_A and Jdot v = R_RA (Jdot v)_A, since R_RA is constant.
    """

    def __init__(self, plant, *, name: str, frame_A, frame_B, R_AR: RotationMatrix):
        self._relative = RelativeOrientation(plant, name=name, frame_A=frame_A, frame_B=frame_B)
        self.name = name
        self.num_y = 4
        self.num_ydot = 3
        self._frame_A = frame_A
        self._frame_B = frame_B
        self._R_RA = R_AR.inverse()
        self._R_RA_matrix = self._R_RA.matrix()

    def EquivalenceKey(self):
        if type(self) is not OrientationInReference:
            return None
        return (
            OrientationInReference,
            self._relative.EquivalenceKey(),
            tuple(np.round(self._R_RA_matrix, 12).ravel()),
        )

    def CalcY(self, plant, plant_context):
        R_AB = self._frame_B.CalcRotationMatrix(plant_context, self._frame_A)
        q = (self._R_RA @ R_AB).ToQuaternion().wxyz()
        return -q if q[0] < 0 else q

    def CalcJacobian(self, plant, plant_context):
        return self._R_RA_matrix @ self._relative.CalcJacobian(plant, plant_context)

    def CalcBias(self, plant, plant_context):
        return self._R_RA_matrix @ self._relative.CalcBias(plant, plant_context)


class BookSituation(LeafSystem):
    """The situation vectors that responsibility models read, from the book's pose.

    .. pydrake_system::

        name: BookSituation
        input_ports:
        - plant_state
        output_ports:
        - book_up_axis
        - book_position

    ``plant_state`` is the plant's [q; v]. ``book_up_axis`` (3) is the book frame's z axis (its
    0.24 m height) in the world: (0, 0, 1) when the book stands upright, horizontal when it
    lies flat. ``book_position`` (3, m) is the book's centre in the world. Both are computed
    from the book's floating-joint quaternion and translation in q (no scratch context).
    """

    def __init__(self, scene: RobotScene):
        super().__init__()
        self.set_name("situation")
        plant = scene.plant
        body = scene.book_body
        if not body.is_floating_base_body():
            raise ValueError("BookSituation: the book must be a floating body")
        start = body.floating_positions_start()
        self._q_index = start
        nx = plant.num_positions() + plant.num_velocities()
        self._plant_state = self.DeclareVectorInputPort(name="plant_state", size=nx)
        tickets = {self._plant_state.ticket()}
        self._up = self.DeclareVectorOutputPort(
            name="book_up_axis", size=3, calc=self._calc_up, prerequisites_of_calc=tickets
        )
        self._position = self.DeclareVectorOutputPort(
            name="book_position", size=3, calc=self._calc_position, prerequisites_of_calc=tickets
        )

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_output(self, situation: str) -> OutputPort:
        """The output port of a situation name (``"book_up_axis"`` or ``"book_position"``)."""
        return {"book_up_axis": self._up, "book_position": self._position}[situation]

    def _calc_up(self, context, output) -> None:
        w, x, y, z = self._plant_state.Eval(context)[self._q_index : self._q_index + 4]
        n2 = w * w + x * x + y * y + z * z
        # Third column of the rotation matrix of the (possibly unnormalised) quaternion.
        output.SetFromVector(
            np.array([2 * (x * z + w * y), 2 * (y * z - w * x), w * w - x * x - y * y + z * z])
            / n2
        )

    def _calc_position(self, context, output) -> None:
        i = self._q_index + 4
        output.SetFromVector(self._plant_state.Eval(context)[i : i + 3])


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
        rest = 1.0
        for port in self._inputs:
            rest *= 1.0 - min(1.0, max(0.0, float(port.Eval(context)[0])))
        output.SetAtIndex(0, 1.0 - rest)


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
        situation: the :class:`BookSituation` system.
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
    situation: BookSituation
    task_coordinates: dict[str, TaskCoordinate]


def _coordinate(scene: RobotScene, name: str, part: PrimitivePart, where: str) -> TaskCoordinate:
    plant = scene.plant
    c = part.coordinate
    H = scene.hand_frame
    book = scene.book_body.body_frame()
    table = plant.GetFrameByName(TABLE_TOP_FRAME_NAME, scene.table)
    if isinstance(c, HandPositionInBook):
        return RelativePosition(plant, name=name, frame_A=book, frame_B=H, p_BQ_B=c.p_HQ_H)
    if isinstance(c, HandPositionInTable):
        return RelativePosition(plant, name=name, frame_A=table, frame_B=H, p_BQ_B=c.p_HQ_H)
    if isinstance(c, (HandOrientationInBook, HandOrientationInTable)):
        R_AR = RotationMatrix(RollPitchYaw(np.radians(np.asarray(c.reference_rpy_deg, float))))
        frame_A = book if isinstance(c, HandOrientationInBook) else table
        return OrientationInReference(plant, name=name, frame_A=frame_A, frame_B=H, R_AR=R_AR)
    if isinstance(c, HandHeightAboveTable):
        X_BH = H.GetFixedPoseInBodyFrame()
        p_BQ = X_BH.multiply(np.asarray(c.p_HQ_H, dtype=float))
        return HeightAboveTable(
            plant, name=name, body=H.body(), table_top_height=scene.table_top_height,
            p_BQ_B=[p_BQ],
        )
    if isinstance(c, FingerJoints):
        joints = []
        for k, joint_name in enumerate(c.joints):
            if not plant.HasJointNamed(joint_name, scene.hand):
                raise InputError(
                    f"{where}.coordinate.joints[{k}]: unknown hand joint {joint_name!r}"
                )
            joints.append(plant.GetJointByName(joint_name, scene.hand))
        actuated = {j.index() for j in scene.hand_actuated_joints}
        for k, joint in enumerate(joints):
            if joint.index() not in actuated:
                raise InputError(
                    f"{where}.coordinate.joints[{k}]: expected an actuated hand joint "
                    f"{[j.name() for j in scene.hand_actuated_joints]}, got {joint.name()!r}"
                )
        return JointPositions(plant, name=name, joints=joints)
    raise InputError(f"{where}.coordinate: unsupported coordinate {c!r}")  # pragma: no cover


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


def _primitive(name: str, part: PrimitivePart) -> MovementPrimitive:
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

    situation = builder.AddSystem(BookSituation(scene))
    builder.Connect(plant.get_state_output_port(), situation.get_plant_state_input_port())

    grasp_force = None
    needs_force = any(
        isinstance(part.primitive, FingersCloseConfig)
        for primitive in spec.primitives.values()
        for part in primitive.parts
    )
    if needs_force:
        fingers = [
            plant.get_body(b)
            for b in plant.GetBodyIndices(scene.hand)
            if plant.get_body(b).name().startswith("bh_finger")
        ]
        grasp_force = builder.AddSystem(
            GraspForceSensor(plant, finger_bodies=fingers, object_body=scene.book_body)
        )
        builder.Connect(
            plant.get_contact_results_output_port(), grasp_force.get_contact_results_input_port()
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
            coordinate = _coordinate(scene, name, part, key)
            coordinate_system = _coordinate_system(
                builder, plant, coordinate, kind=type(part.coordinate).__name__,
                shared=coordinate_systems,
            )
            mp = builder.AddSystem(_primitive(name, part))
            connect_task_state(
                builder,
                y=coordinate_system.get_y_output_port(),
                ydot=coordinate_system.get_ydot_output_port(),
                primitive=mp,
            )
            if mp.get_situation_input_port() is not None:
                source = situation.get_output(part.situation)
                if source.size() != mp.get_situation_input_port().size():
                    raise InputError(
                        f"{key}.primitive.responsibility: expected a model of dimension "
                        f"{source.size()} (the size of {part.situation}), got "
                        f"{mp.get_situation_input_port().size()}"
                    )
                builder.Connect(source, mp.get_situation_input_port())
            if isinstance(mp, FingersClosePrimitive):
                builder.Connect(
                    grasp_force.get_grasp_force_output_port(), mp.get_grasp_force_input_port()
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
        builder.Connect(ad.GetOutputPort("child_activation"), demux.get_input_port(0))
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

    couplings = [
        (plant.GetJointByName(f, scene.hand), plant.GetJointByName(leader, scene.hand), ratio)
        for f, (leader, ratio) in HAND_COUPLINGS.items()
    ]
    # Per-part task gains of the spec, over those of the caller's config.
    config = controller_config or TaskSpaceControllerConfig()
    gains = dict(config.task_gains)
    for mp_name, mp_spec in spec.primitives.items():
        for part in mp_spec.parts:
            name = mp_name if len(mp_spec.parts) == 1 else f"{mp_name}.{part.name}"
            if part.task_gain > 0.0 and name not in gains:
                gains[name] = float(part.task_gain)
    config = dataclasses.replace(config, task_gains=gains)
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
    "BookSituation",
    "OrientationInReference",
    "PrimitiveSignals",
    "SkillHierarchy",
    "add_skill_hierarchy",
]
