"""The one build of a skill hierarchy: its systems and their wiring, as one sub-Diagram.

:func:`BuildSkillHierarchyDiagram` turns a :class:`~drake_hds.skills.SkillSpec` and a robot
scene into a Diagram (named ``"skill_hierarchy"``) of

- one :class:`~drake_hds.primitives.TaskKinematics` (``"task_kinematics"``): every task
  coordinate of every primitive part, once per plant state;
- one :class:`~drake_hds.skills.situation.BodySituation` (``"situation"``) for the
  responsibility models, and a :class:`~drake_hds.primitives.GraspForceSensor` per body that a
  Fingers Close part grasps;
- per primitive, one :class:`~drake_hds.primitives.MovementPrimitive` (named after it) of all
  its parts; per skill, one :class:`~drake_hds.neural.ActivationDynamics` (named after it), or,
  with ``coordinator="behaviour_tree"``, one
  :class:`~drake_hds.coordination.BehaviourTreeCoordinator` in place of them all;
- the task-space controller (``"task_space_controller"``, paper Eq. 2),
  :class:`~drake_hds.control.MergedTaskSpaceInverseDynamics`, optionally sampled by a
  zero-order hold (``controller_period``, like the real WAM's 500 Hz loop).

The wiring follows the :class:`~drake_hds.skills.graph.HierarchyGraph`: a parent's
``child_activation`` goes to each child, which reads its own element; each child's ``signals``
(g, r, p) go to its parents; every primitive reads the kinematics' ``task_states`` and the
``situation`` whole, each part its own block; each primitive's ``command`` goes to the
controller. No Multiplexer or Demultiplexer sits in the per-step path; a primitive used by
several skills combines their activations itself (the probabilistic OR). Nothing schedules an
activation by time or by state logic: the root's ``activation`` is the only time-based input,
and everything that switches is the activation dynamics (or the tree).

**Time.** The MPs and ADs take ``time_step`` (by default the plant's): advancing with a
discrete plant's step, each output is computed once per step (the plant's update and the
hierarchy's read one context); 0 gives them continuous state for an integrator. The
look-ahead builds its copy with its own, longer step.

**Ports of the sub-Diagram**:

- inputs ``plant_state`` (the plant's [q; v]), ``generalized_acceleration`` (the plant's
  output of that name; only where the hierarchy steps with a discrete plant, see
  :class:`~drake_hds.primitives.TaskKinematics`), ``contact_results`` (the plant's contact
  results, for the grasp-force sensors; only with a Fingers Close part),
  ``root_activation`` (1) and ``predicted_cost`` (1: C, to every activation dynamics with
  w_c != 0, or to the tree);
- output ``actuation`` (the plant's actuation input), and ``acceleration``: the controlled
  joints' desired accelerations (arm joints, then the actuated hand joints), for a kinematic
  model of the robot (the predictor's);
- for logging (``logging_outputs``): ``<name>.activation`` (1) and ``<name>.signals`` (3:
  g, r, p as its parents see them) for every primitive and skill, and per skill
  ``<skill>.child_activation``, ``<skill>.potential``, ``<skill>.cost_inhibition``,
  ``<skill>.stimulus`` (N each) and ``<skill>.stimulus_terms`` (6 N, term-major) (with a tree:
  activation, child_activation and signals only), and ``<model>::<body>.grasp`` (2: the
  grasp force and held load of :class:`~drake_hds.primitives.GraspForceSensor`) for every
  body a Fingers Close part grasps. Outputs that nothing reads cost nothing;
- ``state``: every MP and AD state (with a tree: every MP state, then the tree's), in the
  order of :meth:`SkillHierarchyDiagram.StateLayout`; a Multiplexer that only the predictor
  reads (every 0.1 s).

The initial state is each system's own: the ADs rest (u = h, c = 0); each MP's
initialisation event sets y_hat = y (and its DS state) from the task state when a Simulator
initialises, so its prediction error starts at 0.

Long because it is the one build: the live hierarchy, the predictor's copy and every tool
call :func:`BuildSkillHierarchyDiagram`, and the part lookups it wires with (frames, hull
points, grasped bodies, hand couplings) are its own; splitting the wiring would make two
places that must agree.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import Frame, Joint, ModelInstanceIndex, RigidBody
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Multiplexer, ZeroOrderHold

from drake_hds.control import MergedTaskSpaceInverseDynamics, TaskSpaceControllerConfig
from drake_hds.coordination.behaviour_tree import (
    COORDINATORS,
    BehaviourTreeConfig,
    BehaviourTreeCoordinator,
)
from drake_hds.errors import InputError
from drake_hds.neural import ActivationDynamics
from drake_hds.primitives import (
    FingersCloseLaw,
    GraspForceSensor,
    InputLayout,
    LinearAttractorLaw,
    MovementPrimitive,
    PartLaw,
    ReachResponsibility,
    TaskKinematics,
)
from drake_hds.primitives import task_coordinates as tc
from drake_hds.primitives.laws import make_law
from drake_hds.primitives.task_coordinates import TaskCoordinate
from drake_hds.robot import HAND_COUPLINGS, Reach, RobotScene, measure_reach
from drake_hds.skills.graph import HierarchyGraph, part_name
from drake_hds.skills.situation import BodySituation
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

# --------------------------------------------------------------------------------------------
# Names of the plant.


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


def _model_names(plant) -> list[str]:
    return [
        plant.GetModelInstanceName(ModelInstanceIndex(i))
        for i in range(plant.num_model_instances())
    ]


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


def hull_points(scene_graph, plant, body: RigidBody) -> np.ndarray:
    """Points (K, 3) on the extremes of ``body``'s collision geometries, in its frame: the
    corners of a box; four points (90 deg apart) on each rim of a cylinder, as on a capsule's
    with its two poles; the six axis points of a sphere. Their highest and lowest give the
    body's top and its lowest point: exact for a box, for an upright cylinder and for a
    sphere's poles, within r (1 - cos 45 deg) where a round face is down between two points.

    Raises:
        ValueError: the body has none of those collision geometries.
    """
    inspector = scene_graph.model_inspector()
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    ring = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    points = []
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(geometry_id)
        X_BG = inspector.GetPoseInFrame(geometry_id)
        if isinstance(shape, Box):
            half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
            p_GP = signs * half
        elif isinstance(shape, (Cylinder, Capsule)):
            r, z = shape.radius(), shape.length() / 2
            p_GP = np.vstack([np.column_stack([r * ring, np.full(4, side * z)])
                              for side in (-1, 1)])
            if isinstance(shape, Capsule):
                p_GP = np.vstack([p_GP, [[0, 0, -z - r], [0, 0, z + r]]])
        elif isinstance(shape, Sphere):
            p_GP = shape.radius() * np.vstack([np.eye(3), -np.eye(3)])
        else:
            continue
        points.extend(X_BG @ p for p in p_GP)
    if not points:
        raise ValueError(f"body '{body.name()}' has no box, cylinder, capsule or sphere "
                         f"collision geometry")
    return np.array(points)


# --------------------------------------------------------------------------------------------
# The pieces of a part: its coordinate and its law.


def make_coordinate(
    scene: RobotScene, name: str, part: PrimitivePart, where: str
) -> TaskCoordinate:
    """The task coordinate of a part, with every name checked against the plant."""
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
        """The hull points of relative_to's body, in relative_to."""
        try:
            p_BP = hull_points(scene.scene_graph, plant, relative_to.body())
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


def part_law(name: str, part: PrimitivePart) -> PartLaw:
    """The law of a part's primitive config (its name set to the part's task name)."""
    config = dataclasses.replace(part.primitive, name=name)
    if isinstance(config, FingersCloseConfig):
        return FingersCloseLaw(config)
    if isinstance(config, FingersOpenConfig):
        return LinearAttractorLaw(config.as_attractor())
    return make_law(config)


def with_measured_reach(part: PrimitivePart, plant, where: str,
                        reaches: dict[tuple[str, str], Reach] | None = None) -> PrimitivePart:
    """``part`` with its :class:`~drake_hds.primitives.ReachResponsibility`'s ``center`` and
    ``reach`` measured on ``plant`` (:func:`~drake_hds.robot.measure_reach`) where the spec
    leaves them out; any other part unchanged. ``reaches`` caches measurements by (shoulder,
    tool) frame names; ``where`` is the part's key for messages."""
    r = part.primitive.responsibility
    if not isinstance(r, ReachResponsibility) or r.measured:
        return part
    reaches = {} if reaches is None else reaches
    key = (r.shoulder, r.tool)
    if key not in reaches:
        shoulder = find_in_plant(plant, r.shoulder, "frame", f"{where}.responsibility.shoulder")
        tool = find_in_plant(plant, r.tool, "frame", f"{where}.responsibility.tool")
        reaches[key] = measure_reach(plant, shoulder, tool)
    reach = reaches[key]
    measured = dataclasses.replace(r, center=[float(c) for c in reach.center],
                                   reach=reach.radius)
    return dataclasses.replace(
        part, primitive=dataclasses.replace(part.primitive, responsibility=measured))


def situation_bodies(spec: SkillSpec, plant) -> dict[tuple[str, int], RigidBody]:
    """(primitive, part index) -> the body whose situation the part's responsibility reads."""
    where = spec.source or "<skill spec>"
    return {
        (mp_name, k): find_in_plant(plant, part.situation.body, "body",
                                    f"{where}: primitives.{mp_name}.parts[{k}].situation.body")
        for mp_name, mp_spec in spec.primitives.items()
        for k, part in enumerate(mp_spec.parts) if part.situation is not None
    }


def grasped_bodies(spec: SkillSpec, plant) -> dict[tuple[str, int], RigidBody]:
    """(primitive, part index) -> the body that a Fingers Close part grasps."""
    where = spec.source or "<skill spec>"
    return {
        (mp_name, k): find_in_plant(
            plant, part.primitive.grasped_body, "body",
            f"{where}: primitives.{mp_name}.parts[{k}].primitive.grasped_body")
        for mp_name, mp_spec in spec.primitives.items()
        for k, part in enumerate(mp_spec.parts) if isinstance(part.primitive, FingersCloseConfig)
    }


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
    ``task_gains`` take precedence).

    Raises:
        InputError: a caller's task gain names no task of the spec (the tasks are the parts,
            ``<primitive>.<part>``, or the primitive's name where it has one part).
    """
    config = controller_config or TaskSpaceControllerConfig()
    gains = dict(config.task_gains)
    tasks = []
    for mp_name, mp_spec in spec.primitives.items():
        for part in mp_spec.parts:
            name = part_name(mp_name, mp_spec, part)
            tasks.append(name)
            if part.task_gain > 0.0 and name not in gains:
                gains[name] = float(part.task_gain)
    unknown = [name for name in config.task_gains if name not in tasks]
    if unknown:
        raise InputError(f"controller.task_gains: expected tasks of {spec.source or 'the spec'} "
                         f"({', '.join(tasks)}), got {unknown}")
    return dataclasses.replace(config, task_gains=gains)


# --------------------------------------------------------------------------------------------
# The built hierarchy.


@dataclass
class StateBlock:
    """Where one system's state sits in the hierarchy's state vector."""

    name: str
    kind: str  # "primitive", "activation_dynamics" or "behaviour_tree" (discrete state)
    start: int
    size: int


@dataclass
class SkillHierarchyDiagram:
    """What :func:`BuildSkillHierarchyDiagram` built.

    Attributes:
        diagram: the sub-Diagram (add it to a builder, then wire its ports by name, or use
            :func:`add_skill_hierarchy`).
        spec: the spec it was built from; graph: its :class:`HierarchyGraph`.
        scene: the robot scene whose plant it controls.
        skills: the skill names, in the spec's order.
        primitives: primitive name -> its part (task) names.
        names: every primitive and skill that has ``<name>.activation`` / ``.signals``
            outputs (none without logging outputs).
        mp_systems: primitive name -> its MovementPrimitive.
        ad_systems: skill name -> its ActivationDynamics (empty with a tree).
        kinematics, controller, situation: the TaskKinematics, the controller and the
            BodySituation.
        time_step: the MPs' and ADs' step (0: continuous).
        coordinator: ``"activation_dynamics"`` or ``"behaviour_tree"``.
        tree: the :class:`~drake_hds.coordination.BehaviourTreeCoordinator`, or None.
        reach: part (task) name -> (the body its situation reads, ``"<model>::<body>"``; its
            ReachResponsibility with ``center`` and ``reach`` measured), for every part that
            has one.
    """

    diagram: Diagram
    spec: SkillSpec
    graph: HierarchyGraph
    scene: RobotScene
    skills: list[str]
    primitives: dict[str, list[str]]
    names: list[str]
    mp_systems: dict[str, MovementPrimitive]
    ad_systems: dict[str, ActivationDynamics]
    kinematics: TaskKinematics
    controller: MergedTaskSpaceInverseDynamics
    situation: BodySituation
    time_step: float
    blocks: list[StateBlock] = field(default_factory=list)
    coordinator: str = "activation_dynamics"
    tree: BehaviourTreeCoordinator | None = None
    reach: dict[str, tuple[str, ReachResponsibility]] = field(default_factory=dict)

    def StateLayout(self) -> list[StateBlock]:
        """The blocks of the state vector: one per AD, then one per MP (then the tree)."""
        return list(self.blocks)

    @property
    def num_states(self) -> int:
        return sum(b.size for b in self.blocks)

    def _system(self, block: StateBlock):
        if block.kind == "behaviour_tree":
            return self.tree
        if block.kind == "activation_dynamics":
            return self.ad_systems[block.name]
        return self.mp_systems[block.name]

    def GetStateVector(self, root_context) -> np.ndarray:
        """Every MP and AD state (and the tree's), in :meth:`StateLayout` order (a copy)."""
        pieces = []
        for block in self.blocks:
            system = self._system(block)
            context = system.GetMyContextFromRoot(root_context)
            if block.kind == "behaviour_tree":
                pieces.append(context.get_discrete_state_vector().CopyToVector())
            else:
                pieces.append(system.GetStateVector(context))
        return np.concatenate(pieces) if pieces else np.zeros(0)

    def SetStateVector(self, root_context, x: Sequence[float]) -> None:
        """Sets every MP and AD state (and the tree's) from a vector in :meth:`StateLayout`
        order.

        Raises:
            ValueError: x has the wrong size or is not finite.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.num_states,) or not np.isfinite(x).all():
            raise ValueError(
                f"SkillHierarchyDiagram.SetStateVector: expected {self.num_states} finite "
                f"numbers, got shape {x.shape}"
            )
        for block in self.blocks:
            system = self._system(block)
            context = system.GetMyMutableContextFromRoot(root_context)
            value = x[block.start : block.start + block.size]
            if block.kind == "behaviour_tree":
                context.SetDiscreteState(value)
            else:
                system.SetStateVector(context, value)
        self.UpdateHeldOutputs(root_context)

    def UpdateHeldOutputs(self, root_context) -> None:
        """Sets every MP's and AD's held outputs (with a time step) to their values at the
        states in ``root_context``, as :meth:`SetStateVector` does after setting them.

        In the order of what each reads: the MPs (their signals read the plant only), the
        ADs from the root down (a gated child_activation reads the parent's) and the MPs
        again (their command reads their ADs' child_activation), so that every held output
        is what an update at these states computes.
        """
        if self.time_step == 0:
            return
        mps = list(self.mp_systems.values())
        top_down = [self.ad_systems[s] for s in self.graph.top_down() if s in self.ad_systems]
        for systems in (mps, top_down, mps):
            for system in systems:
                system.UpdateHeldOutputs(system.GetMyMutableContextFromRoot(root_context))


def BuildSkillHierarchyDiagram(
    spec: SkillSpec,
    scene: RobotScene,
    *,
    time_step: float | None = None,
    controller_config: TaskSpaceControllerConfig | None = None,
    controller_period: float = 0.0,
    logging_outputs: bool = True,
    name: str = "skill_hierarchy",
    coordinator: str = "activation_dynamics",
    behaviour_tree: BehaviourTreeConfig | None = None,
    predicted_cost_period: float = 0.0,
    next_task_rates: bool | None = None,
) -> SkillHierarchyDiagram:
    """Builds the hierarchy of ``spec`` for ``scene``'s plant as one sub-Diagram (see the
    module docstring).

    Args:
        spec: the skill spec.
        scene: the robot scene (its plant is finalized; it is not part of the sub-Diagram).
        time_step: the MPs' and ADs' step [s]; None: the plant's; 0: continuous state.
        controller_config: the controller's gains (the spec's task gains are added).
        controller_period: 0 for a controller evaluated whenever the plant needs actuation;
            > 0 for one sampled by a zero-order hold with this period (s); the plant's own
            step is the same as 0 (a hold at that period would only delay the actuation).
        logging_outputs: whether to export the logging outputs. Unread outputs are never
            evaluated, so this only keeps a look-ahead's diagram small.
        coordinator: ``"activation_dynamics"`` (the paper's); ``"behaviour_tree"``: a
            :class:`~drake_hds.coordination.BehaviourTreeCoordinator` in place of every AD,
            which reads every MP's signals and the root activation and drives the MPs'
            activations where the ADs' outputs did; it reads ``predicted_cost``, and the
            state vector holds the MP states and then the tree's discrete state.
        behaviour_tree: the tree's settings (coordinator ``"behaviour_tree"``).
        predicted_cost_period: the period of the predictor that feeds ``predicted_cost``
            [s], for the tree (see :class:`~drake_hds.coordination.BehaviourTreeCoordinator`).
        next_task_rates: whether the primitives read the rate of y over the coming step (the
            kinematics' ``next_task_states``, from the input ``generalized_acceleration``) for
            a semi-implicit robot model; None: where the hierarchy steps with a discrete
            plant (``time_step`` is the plant's).

    Raises:
        InputError: the spec is invalid, or names a frame, body or joint the scene lacks.
        ValueError: a controller config, period or step that is not valid.
    """
    validate_skill_spec(spec)
    if coordinator not in COORDINATORS:
        raise ValueError(
            f"BuildSkillHierarchyDiagram.coordinator: expected one of {list(COORDINATORS)}, "
            f"got {coordinator!r}"
        )
    for key, value in (("controller_period", controller_period),
                       ("time_step", 0.0 if time_step is None else time_step)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value >= 0):
            raise ValueError(f"BuildSkillHierarchyDiagram.{key}: expected a period >= 0 s, "
                             f"got {value!r}")
    plant = scene.plant
    time_step = float(plant.time_step() if time_step is None else time_step)
    use_tree = coordinator == "behaviour_tree"
    where = spec.source or "<skill spec>"
    graph = HierarchyGraph.FromSpec(spec)
    builder = DiagramBuilder()

    # Task coordinates (one TaskKinematics for every part), the situation and the sensors.
    coordinates: dict[str, TaskCoordinate] = {}
    for mp_name, mp_spec in spec.primitives.items():
        for k, part in enumerate(mp_spec.parts):
            pname = part_name(mp_name, mp_spec, part)
            coordinates[pname] = make_coordinate(
                scene, pname, part, f"{where}: primitives.{mp_name}.parts[{k}]")
    kinematics = builder.AddSystem(TaskKinematics(plant, list(coordinates.values()),
                                                  time_step=time_step or None))
    # The primitives' updates read the rate of y over the coming plant step where they step
    # with the plant: the plant's acceleration, an input of the sub-Diagram.
    with_plant = time_step > 0 and (
        abs(time_step - plant.time_step()) < 1e-12 if next_task_rates is None
        else bool(next_task_rates))
    situated = situation_bodies(spec, plant)
    situation = builder.AddSystem(BodySituation(plant, [
        (body, spec.primitives[mp].parts[k].situation.signal) for (mp, k), body in situated.items()
    ]))
    grasped = grasped_bodies(spec, plant)
    fingers = [plant.get_body(b) for b in plant.GetBodyIndices(scene.hand)
               if plant.get_body(b).name().startswith("bh_finger")]
    sensors: dict[int, GraspForceSensor] = {}
    for body in grasped.values():
        if int(body.index()) not in sensors:
            sensor = builder.AddSystem(GraspForceSensor(plant, finger_bodies=fingers,
                                                        object_body=body))
            sensor.set_name(f"{plant.GetModelInstanceName(body.model_instance())}::"
                            f"{body.name()}.grasp")
            sensors[int(body.index())] = sensor

    # The primitives.
    mp_systems: dict[str, MovementPrimitive] = {}
    reaches: dict[tuple[str, str], Reach] = {}
    reach: dict[str, tuple[str, ReachResponsibility]] = {}
    for mp_name, mp_spec in spec.primitives.items():
        laws, task_starts, situation_starts = [], [], []
        for k, part in enumerate(mp_spec.parts):
            pname = part_name(mp_name, mp_spec, part)
            part = with_measured_reach(part, plant, f"{where}: primitives.{mp_name}.parts[{k}]"
                                       ".primitive", reaches)
            if isinstance(part.primitive.responsibility, ReachResponsibility):
                reach[pname] = (part.situation.body if part.situation else "",
                                part.primitive.responsibility)
            law = part_law(pname, part)
            laws.append(law)
            task_starts.append(kinematics.task_state_slice(
                kinematics.coordinate_index(pname)).start)
            reads = law.responsibility.source == "situation" and law.responsibility.size > 0
            if reads:
                body = situated[(mp_name, k)]
                if law.responsibility.size != BodySituation.SIZE:
                    raise InputError(
                        f"{where}: primitives.{mp_name}.parts[{k}].primitive.responsibility: "
                        f"expected a model of dimension {BodySituation.SIZE} (the size of the "
                        f"situation's {part.situation.signal}), got {law.responsibility.size}")
                situation_starts.append(situation.start(body, part.situation.signal))
            else:
                situation_starts.append(-1)
        size = situation.get_situation_output_port().size()
        mp = builder.AddSystem(MovementPrimitive(
            laws, name=mp_name, parents=graph.activation_inputs(mp_name),
            task_state=InputLayout(kinematics.get_task_states_output_port().size(),
                                   tuple(task_starts)),
            situation=InputLayout(size, tuple(situation_starts)) if any(
                s >= 0 for s in situation_starts) else None,
            time_step=time_step,
        ))
        mp_systems[mp_name] = mp
        builder.Connect(kinematics.get_task_states_output_port(), mp.get_task_state_input_port())
        if with_plant:
            builder.Connect(kinematics.get_next_task_states_output_port(),
                            mp.get_next_task_state_input_port())
        if mp.get_situation_input_port() is not None:
            builder.Connect(situation.get_situation_output_port(), mp.get_situation_input_port())
        if mp.get_grasp_input_port() is not None:
            (body,) = {grasped[(mp_name, k)] for k, part in enumerate(mp_spec.parts)
                       if isinstance(part.primitive, FingersCloseConfig)}
            builder.Connect(sensors[int(body.index())].get_grasp_output_port(),
                            mp.get_grasp_input_port())

    # The coordinators: an activation dynamics per skill, or the tree.
    ad_systems: dict[str, ActivationDynamics] = {}
    tree = None
    if use_tree:
        tree = builder.AddNamedSystem("behaviour_tree", BehaviourTreeCoordinator(
            spec, list(spec.primitives), behaviour_tree,
            predicted_cost_period=predicted_cost_period))
        for mp_name in spec.primitives:
            for skill, _ in graph.parents.get(mp_name, ()):
                if skill not in tree.tree.skills:
                    raise InputError(
                        f"{where}: coordinator behaviour_tree: primitive {mp_name!r} has the "
                        f"parent {skill!r}, which is not a skill of the tree")
        sources = {skill: tree.GetOutputPort(f"{skill}.child_activation")
                   for skill in tree.tree.skills}
        for mp_name, mp in mp_systems.items():
            builder.Connect(mp.get_signals_output_port(),
                            tree.get_primitive_signals_input_port(mp_name))
    else:
        for skill, entry in spec.skills.items():
            ad_systems[skill] = builder.AddNamedSystem(skill, ActivationDynamics(
                entry, parents=graph.activation_inputs(skill), time_step=time_step))
        sources = {skill: ad.get_child_activation_output_port()
                   for skill, ad in ad_systems.items()}
        for skill, ad in ad_systems.items():
            for child in graph.children[skill]:
                source = (mp_systems[child] if child in mp_systems else ad_systems[child])
                builder.Connect(source.get_signals_output_port(),
                                ad.get_child_signals_input_port(child))
    children = {**mp_systems, **ad_systems}
    for child, system in children.items():
        if child == spec.root:
            continue
        for k, (skill, _) in enumerate(graph.parents[child]):
            builder.Connect(sources[skill], system.get_activation_input_port(k))

    # The controller.
    config = controller_config_of(spec, controller_config)
    controller = builder.AddNamedSystem("task_space_controller", MergedTaskSpaceInverseDynamics(
        plant, kinematics=kinematics, arm_joints=scene.arm_joints,
        hand_joints=scene.hand_actuated_joints, couplings=hand_couplings(scene),
        primitives=[(mp_name, [coordinates[p] for p in graph.parts[mp_name]])
                    for mp_name in spec.primitives],
        config=config, posture=scene.nominal_q_arm,
    ))
    builder.Connect(kinematics.get_jacobians_output_port(),
                    controller.get_task_jacobians_input_port())
    for mp_name, mp in mp_systems.items():
        builder.Connect(mp.get_command_output_port(), controller.get_command_input_port(mp_name))
    actuation = controller.get_actuation_output_port()
    # A hold at the plant's own step would only delay the actuation by that step: its sample
    # and the plant's step are simultaneous updates, so the plant would apply the sample of
    # the step before. The controller is evaluated once per plant step without one.
    if controller_period > 0 and abs(controller_period - plant.time_step()) > 1e-12:
        hold = builder.AddNamedSystem(
            "controller_hold", ZeroOrderHold(controller_period, actuation.size())
        )
        builder.Connect(actuation, hold.get_input_port())
        actuation = hold.get_output_port()

    # Exported inputs.
    builder.ExportInput(kinematics.get_plant_state_input_port(), "plant_state")
    if with_plant:
        builder.ExportInput(kinematics.get_generalized_acceleration_input_port(),
                            "generalized_acceleration")
    builder.ConnectInput("plant_state", situation.get_plant_state_input_port())
    builder.ConnectInput("plant_state", controller.get_plant_state_input_port())
    for i, sensor in enumerate(sensors.values()):
        if i == 0:
            builder.ExportInput(sensor.get_contact_results_input_port(), "contact_results")
        else:
            builder.ConnectInput("contact_results", sensor.get_contact_results_input_port())
    if use_tree:
        builder.ExportInput(tree.get_root_activation_input_port(), "root_activation")
        builder.ExportInput(tree.get_predicted_cost_input_port(), "predicted_cost")
    else:
        builder.ExportInput(ad_systems[spec.root].get_activation_input_port(), "root_activation")
        # C to every skill that it inhibits (w_c != 0); the root's input if none is (its
        # w_c c_i term is then 0).
        costed = [s for s in graph.skills if spec.skills[s].w_c != 0.0] or [spec.root]
        builder.ExportInput(ad_systems[costed[0]].get_predicted_cost_input_port(),
                            "predicted_cost")
        for skill in costed[1:]:
            builder.ConnectInput("predicted_cost",
                                 ad_systems[skill].get_predicted_cost_input_port())
    builder.ExportOutput(actuation, "actuation")
    builder.ExportOutput(controller.get_acceleration_output_port(), "acceleration")

    # Outputs for logging.
    names: list[str] = []
    if logging_outputs:
        for mp_name, mp in mp_systems.items():
            builder.ExportOutput(mp.get_command_weight_output_port(), f"{mp_name}.activation")
            builder.ExportOutput(mp.get_signals_output_port(), f"{mp_name}.signals")
        if use_tree:
            logged = [spec.root, *tree.tree.skills]
            for skill in logged:
                for port_name in ("activation", "child_activation", "signals"):
                    builder.ExportOutput(tree.GetOutputPort(f"{skill}.{port_name}"),
                                         f"{skill}.{port_name}")
        else:
            logged = list(graph.skills)
            for skill, ad in ad_systems.items():
                for port_name in ("activation", "signals", "child_activation", "potential",
                                  "cost_inhibition", "stimulus", "stimulus_terms"):
                    builder.ExportOutput(ad.GetOutputPort(port_name), f"{skill}.{port_name}")
        names = [*spec.primitives, *logged]
        for sensor in sensors.values():
            builder.ExportOutput(sensor.get_grasp_output_port(), sensor.get_name())

    # The state vector: every AD state, then every MP's, then (with a tree) the tree's.
    blocks, pieces, start = [], [], 0
    for kind, systems in (("activation_dynamics", ad_systems), ("primitive", mp_systems)):
        for system_name, system in systems.items():
            port = system.get_state_output_port()
            blocks.append(StateBlock(system_name, kind, start, port.size()))
            pieces.append(port)
            start += port.size()
    if use_tree:
        port = tree.get_state_output_port()
        blocks.append(StateBlock(tree.get_name(), "behaviour_tree", start, port.size()))
        pieces.append(port)
    state = builder.AddNamedSystem("state", Multiplexer([p.size() for p in pieces]))
    for i, port in enumerate(pieces):
        builder.Connect(port, state.get_input_port(i))
    builder.ExportOutput(state.get_output_port(0), "state")

    diagram = builder.Build()
    diagram.set_name(name)
    return SkillHierarchyDiagram(
        diagram=diagram, spec=spec, graph=graph, scene=scene, skills=list(graph.skills),
        primitives={m: list(p) for m, p in graph.parts.items()}, names=names,
        mp_systems=mp_systems, ad_systems=ad_systems, kinematics=kinematics,
        controller=controller, situation=situation, time_step=time_step, blocks=blocks,
        coordinator=coordinator, tree=tree, reach=reach,
    )


def add_skill_hierarchy(
    builder: DiagramBuilder, *, spec: SkillSpec, scene: RobotScene, **kwargs
) -> SkillHierarchyDiagram:
    """Builds the hierarchy (:func:`BuildSkillHierarchyDiagram`, with ``kwargs``), adds it to
    ``builder``, in which ``scene`` (add_robot_scene) already is, and wires it to the plant:
    the plant's state and contact results in, the actuation out. Connect a source to its
    ``root_activation`` input and one to its ``predicted_cost`` (or a zero source).

    Returns:
        The built hierarchy; ``hierarchy.diagram`` is the system added.
    """
    hierarchy = BuildSkillHierarchyDiagram(spec, scene, **kwargs)
    sub = builder.AddSystem(hierarchy.diagram)
    plant = scene.plant
    builder.Connect(plant.get_state_output_port(), sub.GetInputPort("plant_state"))
    if sub.HasInputPort("generalized_acceleration"):
        builder.Connect(plant.get_generalized_acceleration_output_port(),
                        sub.GetInputPort("generalized_acceleration"))
    if sub.HasInputPort("contact_results"):
        builder.Connect(plant.get_contact_results_output_port(),
                        sub.GetInputPort("contact_results"))
    builder.Connect(sub.GetOutputPort("actuation"), plant.get_actuation_input_port())
    return hierarchy


__all__ = [
    "BuildSkillHierarchyDiagram",
    "SkillHierarchyDiagram",
    "StateBlock",
    "add_skill_hierarchy",
    "hull_points",
    "controller_config_of",
    "find_in_plant",
    "grasped_bodies",
    "hand_couplings",
    "make_coordinate",
    "part_law",
    "with_measured_reach",
    "situation_bodies",
]
