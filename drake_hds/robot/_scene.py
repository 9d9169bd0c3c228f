"""Plant and scene construction for the Barrett WAM + BarrettHand scenes of ``models/``.

Long because the scene's build (:func:`add_robot_scene`) applies the hand's contact
settings (pads, wrist and pad-end filters) with private helpers that need the scene while it
is being built; the module is private to :mod:`drake_hds.robot`, whose ``__init__`` is its
public face.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddRigidHydroelasticProperties,
    Capsule,
    CollisionFilterDeclaration,
    GeometrySet,
    ProximityProperties,
    RoleAssign,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import LoadModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import Frame, Joint, ModelInstanceIndex, RigidBody, WeldJoint
from pydrake.systems.framework import Context, DiagramBuilder

from drake_hds.errors import InputError
from drake_hds.paths import MODELS_DIR  # the shipped models/, from a wheel or a checkout

#: Scenes shipped with the project: name -> file under ``models/scenes``, one per
#: ``<name>.dmd.yaml`` there (a scene is added by adding its file).
SCENES: dict[str, str] = {
    p.name.removesuffix(".dmd.yaml"): p.name
    for p in sorted((MODELS_DIR / "scenes").glob("*.dmd.yaml"))
}

#: Pad collision geometries of the hand (the palm and the six finger links), by geometry name,
#: and their mesh resolution hints [m] when they are hydroelastic.
HAND_PAD_RESOLUTION_HINTS: dict[str, float] = {
    "palm_collision": 0.01,
    "proximal_collision": 0.006,
    "distal_collision": 0.005,
}


@dataclass(frozen=True)
class HandContact:
    """How the hand's pads (palm and finger links) touch the book, and which hand pairs collide.

    With the plant's default ``contact_model`` (``hydroelastic_with_fallback``) the book
    (compliant hydroelastic) rests on the table (rigid hydroelastic) with a hydroelastic
    contact either way; the pads decide the hand-book contacts:

    Attributes:
        pads: ``"point"``: no hydroelastic representation, so a pad touches the book with one
            point contact per pair (the pads' point stiffness 2e4 N/m in series with the
            book's 1e5 N/m; SAP relaxation time 0.01 s; mu 1.0 with the book's 0.8).
            ``"compliant"``: compliant hydroelastic pads (``hydroelastic_modulus``), a
            compliant-compliant contact patch with the book whose every polygon is one SAP
            constraint (about 70 per finger).  ``"rigid"``: rigid hydroelastic pads.
        hydroelastic_modulus: of compliant pads [Pa].
        resolution_scale: the pads' mesh resolution hints are
            :data:`HAND_PAD_RESOLUTION_HINTS` times this (hydroelastic pads only).
        filter_hand_self_collisions: exclude contact among all the hand's bodies (fingers
            with fingers, fingers with the palm and the sensor), pairs that a grasp of the
            book never uses.  Off by default: it saves no measurable time (the broad phase
            already discards those pairs while the fingers are apart).
    """

    pads: str = "point"
    hydroelastic_modulus: float = 1.0e6
    resolution_scale: float = 1.0
    filter_hand_self_collisions: bool = False

    def __post_init__(self):
        if self.pads not in ("point", "compliant", "rigid"):
            raise ValueError(
                f"HandContact.pads: expected 'point', 'compliant' or 'rigid', got {self.pads!r}"
            )


#: Named hand contact configurations: a scene name ``<scene>_<name>`` (e.g.
#: ``book_upright_hydroelastic``) builds ``<scene>`` with that configuration; a plain scene
#: name uses :data:`DEFAULT_HAND_CONTACT`.  ``"point"``: point-contact pads (the default, an
#: in-contact plant step costs about a free-motion step); ``"hydroelastic"``: compliant
#: hydroelastic pads, 1e6 Pa (the finer contact patches, about 8 times the plant's cost in
#: contact); see ``models/README.md``.
HAND_CONTACTS: dict[str, HandContact] = {
    "point": HandContact(),
    "hydroelastic": HandContact(pads="compliant"),
}
DEFAULT_HAND_CONTACT = "point"

#: Model instance names every scene file must define.  Every other model instance with a
#: free body is one of the scene's objects (:attr:`RobotScene.objects`).
ARM_MODEL = "arm"
HAND_MODEL = "hand"
TABLE_MODEL = "table"

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"wam_joint{i}" for i in range(1, 8))
#: The four actuated hand joints, in actuator order: spread (F1, with F2 coupled to it), then the
#: proximal flexion of F1, F2 and F3.
HAND_ACTUATED_JOINT_NAMES: tuple[str, ...] = ("bh_j11", "bh_j12", "bh_j22", "bh_j32")
#: Couplings written as ``<drake:mimic>`` in bh280.sdf: follower -> (leader, ratio), meaning
#: ``q_follower = ratio * q_leader``.  The plant enforces them as coupler constraints.
HAND_COUPLINGS: dict[str, tuple[str, float]] = {
    "bh_j21": ("bh_j11", 1.0),
    "bh_j13": ("bh_j12", 1.0 / 3.0),
    "bh_j23": ("bh_j22", 1.0 / 3.0),
    "bh_j33": ("bh_j32", 1.0 / 3.0),
}
HAND_FRAME_NAME = "bh_grasp_frame"
WRIST_FT_JOINT_NAME = "bh_wrist_ft_joint"
TABLE_TOP_FRAME_NAME = "table_top"

#: The ready posture (rad): where the arm starts and waits, independent of where the book is. The
#: elbow is bent (2.5 rad) and out to the robot's right (the upper arm leans 0.4 rad from the
#: vertical, mostly towards world -y; elbow at (0.11, -0.22, 1.62)), the hand raised in front of the
#: robot: the hand frame's origin at world (0.343, -0.030, 1.208), 0.46 m above the table top, its
#: +z (out of the palm) along (0.30, 0.44, -0.84), i.e. the palm faces down, forward and a little to
#: the robot's left.  With the hand open, every point of the hand's collision geometry is at least
#: 0.40 m from the book's box anywhere in the workspace of the book scenes (upright: centre at world
#: x 0.72..0.88, y -0.50..-0.30, yaw within 20 deg; flat: centre at x 0.55..0.80, y -0.40..-0.10,
#: yaw within 20 deg).  Every joint is at
#: least 0.6 rad inside its limits; no link comes within 6 cm of the table or of another link (the
#: open fingers' own 3 cm gaps aside); the static joint torques are below 10 N m; no two joint axes
#: are aligned (the hand Jacobian has full rank).  Started from here, inverse kinematics finds the
#: frontal pre-grasp (the hand 12 cm in front of the upright book's centre) wherever the arm reaches
#: it: at 26 of the 27 upright poses x in {0.72, 0.80, 0.88}, y in {-0.50, -0.40, -0.30}, yaw in
#: {-20, 0, 20} deg (the far corner x 0.88, y -0.50, yaw +20 deg is out of reach from any start).
READY_Q_ARM: np.ndarray = np.array([-1.45, 0.4, 1.45, 2.5, 0.3, 0.3, 0.5])
READY_Q_ARM.flags.writeable = False
#: Named arm postures: name -> (7,) joint angles, rad.
POSTURES: dict[str, np.ndarray] = {"ready": READY_Q_ARM}
#: The pre-grasp for the book_upright scene, for controller tests (rad): the hand frame's
#: origin 0.25 m in front of the upright book's centre (world (0.8, -0.4, 0.87)), at
#: (0.55, -0.4, 0.87), with +z along world +x (towards the spine), +x along world +z and +y
#: along world -y.  Solved by inverse kinematics with every joint at least 0.45 rad inside its
#: limits and 2 cm clearance from the table.  It depends on the book's place; the arm's
#: book-independent start is :data:`READY_Q_ARM`.
FRONTAL_PRE_GRASP_Q_ARM: np.ndarray = np.array(
    [-1.2973, 1.4987, 0.6795, 2.0321, -0.9586, -1.1203, -0.6311]
)
FRONTAL_PRE_GRASP_Q_ARM.flags.writeable = False
#: The arm configuration a scene starts in (:attr:`RobotScene.nominal_q_arm`): the ready posture.
NOMINAL_Q_ARM: np.ndarray = READY_Q_ARM
#: Hand configuration (rad) in actuator order (spread, F1, F2, F3): open, F1/F2 opposite F3.
NOMINAL_Q_HAND: np.ndarray = np.zeros(4)


def default_plant_config() -> MultibodyPlantConfig:
    """The plant settings of every scene: discrete SAP, 1 ms, hydroelastic with point fallback,
    output ports computed from the current state.

    SAP is required: the hand's ``<drake:mimic>`` couplings become coupler constraints, which
    only the SAP solver enforces.  Hydroelastic with fallback: the book stands and slides on
    the table with a hydroelastic patch; the hand's pads, without a hydroelastic
    representation by default (:class:`HandContact`), touch it with point contacts.

    ``use_sampled_output_ports`` is off. With sampled ports the plant's step is an
    unrestricted update, which the Simulator applies before the discrete updates of the same
    time; a controller whose own state advances with the plant (the skill hierarchy's MPs and
    ADs) would then read the plant's next state in its update and compute every output twice
    per step. Unsampled, the plant's step is a discrete update like theirs, and all of them
    read one context: the state x_k, and the contact results of the step from it (which the
    step computes anyway, and caches).
    """
    return MultibodyPlantConfig(
        time_step=1e-3,
        discrete_contact_approximation="sap",
        contact_model="hydroelastic_with_fallback",
        use_sampled_output_ports=False,
    )


@dataclass(frozen=True)
class RobotScene:
    """Named handles into a plant built by :func:`add_robot_scene`.

    Attributes:
        plant: the finalised discrete (SAP) MultibodyPlant.
        scene_graph: its SceneGraph.
        arm, hand, table: model instances of the WAM (with its base), the BarrettHand (with
            the wrist force/torque sensor body) and the table.
        objects: the scene's objects, model instance name -> its free rigid body, in model
            instance order: every model instance but the arm, hand and table that has a
            free body (one each), e.g. ``{"book": <the book's body>}`` in the book scenes.
        hand_frame: the grasp centre of the palm (``hand::bh_grasp_frame``), on the palm axis
            0.055 m above the palm surface.  Axes: +z out of the palm (the approach direction),
            +y from the F1/F2 side towards F3 (the direction F1 and F2 close in at spread 0),
            +x from F1 towards F2.
        table_top_height: height of the table's top surface in the world, m.
        arm_joints: the 7 WAM revolute joints, base to tool.
        hand_actuated_joints: the 4 actuated hand joints: spread, F1, F2, F3 proximal flexion.
        hand_coupled_joints: the 4 joints the plant couples to those (F2 spread, three distal).
        actuated_joints: the 11 actuated joints in the plant's actuator order
            (``arm_joints + hand_actuated_joints``), i.e. the order of the actuation input.
        nominal_q_arm: (7,) arm configuration the scene starts in: the ready posture
            :data:`READY_Q_ARM` (hand raised in front of the robot, at least 0.40 m from the
            book anywhere in the workspace).  :data:`FRONTAL_PRE_GRASP_Q_ARM` is the former
            nominal configuration, the frontal pre-grasp of the book_upright scene.
        nominal_q_hand: (4,) actuated hand configuration (open) in actuator order.
        wrist_ft_joint: the weld between the force/torque sensor body and the hand base.  Its
            reaction wrench (``plant.get_reaction_forces_output_port()``) is the wrench the
            sensor applies on the hand, at the hand base frame, expressed in that frame.
        scene_file: the model directives file the scene was built from.
        hand_contact: the hand's contact configuration the scene was built with.
    """

    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: ModelInstanceIndex
    hand: ModelInstanceIndex
    table: ModelInstanceIndex
    objects: dict[str, RigidBody]
    hand_frame: Frame
    table_top_height: float
    arm_joints: list[Joint]
    hand_actuated_joints: list[Joint]
    hand_coupled_joints: list[Joint]
    actuated_joints: list[Joint]
    nominal_q_arm: np.ndarray
    nominal_q_hand: np.ndarray
    wrist_ft_joint: Joint
    scene_file: Path = dataclasses.field(default_factory=Path)
    hand_contact: HandContact = dataclasses.field(default_factory=HandContact)

    def object_body(self, name: str | None = None, *, key: str = "object") -> RigidBody:
        """The free body of the object ``name``, or of the scene's only object if ``name`` is
        None. Raises InputError naming ``key`` if there is no such object (or, without a
        name, not exactly one)."""
        if name is None and len(self.objects) == 1:
            return next(iter(self.objects.values()))
        if name is not None and name in self.objects:
            return self.objects[name]
        got = (f"got {name!r}" if name is not None
               else f"the scene has {len(self.objects)}; name one")
        raise InputError(f"{key}: expected one of the objects {list(self.objects)} of the scene "
                         f"{self.scene_file.name}, {got}")

    @property
    def arm_position_indices(self) -> list[int]:
        """Indices of the 7 arm joint angles in the plant's generalized position q."""
        return [j.position_start() for j in self.arm_joints]

    @property
    def arm_velocity_indices(self) -> list[int]:
        """Indices of the 7 arm joint velocities in the plant's generalized velocity v."""
        return [j.velocity_start() for j in self.arm_joints]

    @property
    def hand_velocity_indices(self) -> list[int]:
        """Indices of all 8 hand joint velocities in v (actuated and coupled)."""
        joints = self.plant.GetJointIndices(self.hand)
        return sorted(
            self.plant.get_joint(j).velocity_start()
            for j in joints
            if self.plant.get_joint(j).num_velocities() == 1
        )

    @property
    def robot_velocity_indices(self) -> list[int]:
        """Indices of the arm + hand velocities (15) in v, arm first."""
        return self.arm_velocity_indices + self.hand_velocity_indices

    @property
    def actuated_position_indices(self) -> list[int]:
        """Indices in the plant's q of the 11 actuated joints, in actuator order."""
        return [j.position_start() for j in self.actuated_joints]

    @property
    def actuated_velocity_indices(self) -> list[int]:
        """Indices in the plant's v of the 11 actuated joints, in actuator order."""
        return [j.velocity_start() for j in self.actuated_joints]


def scene_names() -> list[str]:
    """Every scene name :func:`add_robot_scene` accepts: the shipped scenes and their
    ``<scene>_<hand contact>`` variants (:data:`HAND_CONTACTS`)."""
    return [*SCENES, *(f"{s}_{c}" for s in SCENES for c in HAND_CONTACTS)]


def resolve_scene(scene: str | Path) -> tuple[Path, HandContact]:
    """The model directives file and the hand contact configuration of ``scene``: a shipped
    scene name, a ``<scene>_<hand contact>`` variant of one, or a ``*.dmd.yaml`` path (with
    the default hand contact).

    Raises:
        InputError: ``scene`` is neither a known name nor an existing ``*.dmd.yaml`` file.
    """
    name = str(scene)
    if name in SCENES:
        return MODELS_DIR / "scenes" / SCENES[name], HAND_CONTACTS[DEFAULT_HAND_CONTACT]
    for base, file in SCENES.items():
        contact = name.removeprefix(f"{base}_") if name.startswith(f"{base}_") else None
        if contact in HAND_CONTACTS:
            return MODELS_DIR / "scenes" / file, HAND_CONTACTS[contact]
    path = Path(name)
    if not name.endswith(".dmd.yaml"):
        raise InputError(
            f"scene: expected one of {sorted(SCENES)}, such a name + one of "
            f"{['_' + c for c in HAND_CONTACTS]} or a path to a *.dmd.yaml file, got {name!r}"
        )
    if not path.is_file():
        raise InputError(f"scene: {name}: no such model directives file")
    return path, HAND_CONTACTS[DEFAULT_HAND_CONTACT]


def resolve_scene_file(scene: str | Path) -> Path:
    """The model directives file of ``scene`` (see :func:`resolve_scene`)."""
    return resolve_scene(scene)[0]


def add_robot_scene(
    builder: DiagramBuilder,
    *,
    scene: str | Path,
    plant_config: MultibodyPlantConfig | None = None,
    hand_contact: HandContact | None = None,
) -> RobotScene:
    """Adds the WAM + BarrettHand scene ``scene`` to ``builder`` and finalises the plant.

    Args:
        builder: the diagram builder that receives the MultibodyPlant and SceneGraph.
        scene: ``"book_upright"``, ``"book_flat"``, ``"book_upright_obstacle"``, one of
            those with a hand contact suffix (``"book_upright_hydroelastic"``, see
            :data:`HAND_CONTACTS`) or a path to a Drake model directives file
            (``*.dmd.yaml``) that defines the model instances ``arm``, ``hand`` and ``table``
            from ``package://drake_hds/...``, and any objects (models with one free body).
        plant_config: plant settings; default :func:`default_plant_config` (discrete SAP, 1 ms).
            It must be discrete and use the SAP approximation (the hand's couplings are SAP
            coupler constraints).
        hand_contact: the hand's contact configuration; default the scene's (its name's
            suffix, else :data:`DEFAULT_HAND_CONTACT`).

    Returns:
        The :class:`RobotScene` handles.

    Raises:
        ValueError: ``plant_config`` is continuous or not SAP.
        InputError: the scene is unknown, its file cannot be parsed, or a required model,
            body or frame is missing from it.
    """
    config = default_plant_config() if plant_config is None else plant_config
    if not config.time_step > 0.0:
        raise ValueError(
            f"plant_config.time_step: expected a discrete plant (> 0 s), got {config.time_step}"
        )
    if config.discrete_contact_approximation != "sap":
        raise ValueError(
            "plant_config.discrete_contact_approximation: expected 'sap' (the hand's couplings "
            f"are SAP coupler constraints), got {config.discrete_contact_approximation!r}"
        )
    scene_file, scene_contact = resolve_scene(scene)
    hand_contact = scene_contact if hand_contact is None else hand_contact
    plant, scene_graph = AddMultibodyPlant(config, builder)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))  # package://drake_hds
    try:
        directives = LoadModelDirectives(str(scene_file))
        ProcessModelDirectives(directives, plant, parser)
    except RuntimeError as e:
        first_line = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"scene: {scene_file}: {first_line}") from e

    def instance(name: str) -> ModelInstanceIndex:
        if not plant.HasModelInstanceNamed(name):
            raise InputError(f"scene: {scene_file}: expected a model instance named {name!r}")
        return plant.GetModelInstanceByName(name)

    arm, hand, table = (instance(n) for n in (ARM_MODEL, HAND_MODEL, TABLE_MODEL))
    _filter_wrist_collisions(plant, scene_graph, arm=arm, hand=hand)
    end_points = _apply_hand_contact(plant, scene_graph, hand=hand, contact=hand_contact)
    plant.Finalize()
    _filter_pad_end_points(plant, scene_graph, hand, end_points)

    arm_joints = [plant.GetJointByName(n, arm) for n in ARM_JOINT_NAMES]
    hand_actuated = [plant.GetJointByName(n, hand) for n in HAND_ACTUATED_JOINT_NAMES]
    hand_coupled = [plant.GetJointByName(n, hand) for n in HAND_COUPLINGS]
    actuated = [plant.get_joint_actuator(a).joint() for a in plant.GetJointActuatorIndices()]
    expected = [j.index() for j in arm_joints + hand_actuated]
    if [j.index() for j in actuated] != expected:
        raise InputError(
            f"scene: {scene_file}: expected the 11 actuators {list(ARM_JOINT_NAMES)} + "
            f"{list(HAND_ACTUATED_JOINT_NAMES)}, got {[j.name() for j in actuated]}"
        )
    objects = _scene_objects(plant, scene_file, robot=(arm, hand, table))
    wrist_ft = plant.GetJointByName(WRIST_FT_JOINT_NAME, hand)
    if not isinstance(wrist_ft, WeldJoint):
        raise InputError(f"scene: {scene_file}: {WRIST_FT_JOINT_NAME} must be a weld joint")
    context = plant.CreateDefaultContext()
    table_top = plant.GetFrameByName(TABLE_TOP_FRAME_NAME, table)
    table_top_height = float(table_top.CalcPoseInWorld(context).translation()[2])
    return RobotScene(
        plant=plant,
        scene_graph=scene_graph,
        arm=arm,
        hand=hand,
        table=table,
        objects=objects,
        hand_frame=plant.GetFrameByName(HAND_FRAME_NAME, hand),
        table_top_height=table_top_height,
        arm_joints=arm_joints,
        hand_actuated_joints=hand_actuated,
        hand_coupled_joints=hand_coupled,
        actuated_joints=actuated,
        nominal_q_arm=NOMINAL_Q_ARM.copy(),
        nominal_q_hand=NOMINAL_Q_HAND.copy(),
        wrist_ft_joint=wrist_ft,
        scene_file=scene_file,
        hand_contact=hand_contact,
    )


def _scene_objects(plant: MultibodyPlant, scene_file: Path,
                   robot: tuple[ModelInstanceIndex, ...]) -> dict[str, RigidBody]:
    """The scene's objects: model instance name -> its one free body (see RobotScene)."""
    free: dict[ModelInstanceIndex, list[RigidBody]] = {}
    for index in plant.GetFloatingBaseBodies():
        body = plant.get_body(index)
        free.setdefault(body.model_instance(), []).append(body)
    objects: dict[str, RigidBody] = {}
    for instance in sorted(free, key=int):
        name = plant.GetModelInstanceName(instance)
        if instance in robot:
            raise InputError(f"scene: {scene_file}: model {name!r}: expected no free body "
                             f"(got {[b.name() for b in free[instance]]}); weld it")
        if len(free[instance]) != 1:
            raise InputError(f"scene: {scene_file}: model {name!r}: expected one free body "
                             f"per object, got {[b.name() for b in free[instance]]}")
        objects[name] = free[instance][0]
    return objects


def _filter_wrist_collisions(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    *,
    arm: ModelInstanceIndex,
    hand: ModelInstanceIndex,
) -> None:
    """Excludes contact among the tool plate, the wrist links, the sensor and the palm.

    They touch by construction (the hand is bolted to the plate); each model file already
    filters its own overlapping links, and the plant filters bodies joined by a joint.
    """
    bodies = [plant.GetBodyByName(n, arm) for n in ("wam_link5", "wam_link6", "wam_link7")]
    bodies += [plant.GetBodyByName(n, hand) for n in ("bh_ft_sensor", "bh_base")]
    geometries = GeometrySet()
    for body in bodies:
        geometries.Add(plant.GetCollisionGeometriesForBody(body))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )


def hand_pad_geometries(plant: MultibodyPlant, scene_graph: SceneGraph,
                        hand: ModelInstanceIndex) -> list:
    """The GeometryIds of the hand's pads (see :data:`HAND_PAD_RESOLUTION_HINTS`)."""
    inspector = scene_graph.model_inspector()
    pads = []
    for index in plant.GetBodyIndices(hand):
        for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(index)):
            if inspector.GetName(geometry).split("::")[-1] in HAND_PAD_RESOLUTION_HINTS:
                pads.append(geometry)
    return pads


def _add_pad_end_points(
    plant: MultibodyPlant, scene_graph: SceneGraph, hand: ModelInstanceIndex
) -> None:
    """Registers a sphere at each end of every capsule pad of the hand (see
    :func:`_apply_hand_contact`), named ``<pad>_end0`` and ``<pad>_end1``; returns them by
    their capsule's GeometryId value, for :func:`_filter_pad_end_points` once the plant is
    finalized."""
    inspector = scene_graph.model_inspector()
    capsules = []
    for geometry in hand_pad_geometries(plant, scene_graph, hand):
        shape = inspector.GetShape(geometry)
        if isinstance(shape, Capsule):
            capsules.append((
                shape.radius(), shape.length(), inspector.GetPoseInFrame(geometry),
                plant.GetBodyFromFrameId(inspector.GetFrameId(geometry)),
                ProximityProperties(inspector.GetProximityProperties(geometry)),
                inspector.GetName(geometry).split("::")[-1],
            ))
    # Registering invalidates the inspector's views: read everything first.
    capsule_ids = [g for g in hand_pad_geometries(plant, scene_graph, hand)
                   if isinstance(inspector.GetShape(g), Capsule)]
    ends = {}
    for capsule, (radius, length, X_BG, body, props, name) in zip(
        capsule_ids, capsules, strict=True
    ):
        ends[capsule.get_value()] = [
            plant.RegisterCollisionGeometry(
                body, X_BG @ RigidTransform([0.0, 0.0, sign * length / 2]), Sphere(radius),
                f"{name}_end{k}", ProximityProperties(props),
            )
            for k, sign in enumerate((-1.0, 1.0))
        ]
    return ends


def _filter_pad_end_points(
    plant: MultibodyPlant, scene_graph: SceneGraph, hand: ModelInstanceIndex, ends: dict
) -> None:
    """Filters the end points against every geometry of the hand: they are there to touch
    what the hand holds; contact within the hand stays with the capsules and the model's own
    filters (a proximal link's inner end point sits by the palm, which the capsule may
    touch only where the model allows)."""
    points = [e for pair in ends.values() for e in pair]
    if not points:
        return
    hand_geometries = GeometrySet()
    for index in plant.GetBodyIndices(hand):
        hand_geometries.Add(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(GeometrySet(points), hand_geometries)
    )


def _apply_hand_contact(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    *,
    hand: ModelInstanceIndex,
    contact: HandContact,
) -> dict:
    """Gives the hand's pads the hydroelastic representation ``contact`` asks for (their
    friction, point stiffness and dissipation stay those of the model file), and filters the
    hand's self-collisions if asked.

    Point pads get two more contact points each: a sphere at each end of a finger link's
    capsule (its radius, the capsule's properties). A capsule lying on a face touches it at
    one point, about which the book turns freely; with its ends it holds the book at three
    points along the link, as a contact patch would (without them a flat book tips in the
    hand during the slide at some poses of ``benchmarks/bench_workspace.py``). They are
    filtered against the whole hand once the plant is finalized (see
    :func:`_filter_pad_end_points`).
    """
    ends = _add_pad_end_points(plant, scene_graph, hand) if contact.pads == "point" else {}
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    for geometry in hand_pad_geometries(plant, scene_graph, hand):
        old = inspector.GetProximityProperties(geometry)
        props = ProximityProperties()
        for group in old.GetGroupNames():
            if group == "hydroelastic":
                continue
            for key, value in old.GetPropertiesInGroup(group).items():
                props.AddProperty(group, key, value.get_value())
        hint = (HAND_PAD_RESOLUTION_HINTS[inspector.GetName(geometry).split("::")[-1]]
                * contact.resolution_scale)
        if contact.pads == "compliant":
            AddCompliantHydroelasticProperties(hint, contact.hydroelastic_modulus, props)
        elif contact.pads == "rigid":
            AddRigidHydroelasticProperties(hint, props)
        scene_graph.AssignRole(source, geometry, props, RoleAssign.kReplace)
    if contact.filter_hand_self_collisions:
        geometries = GeometrySet()
        for index in plant.GetBodyIndices(hand):
            geometries.Add(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(geometries)
        )
    return ends


def set_robot_configuration(
    scene: RobotScene,
    plant_context: Context,
    *,
    q_arm: np.ndarray | None = None,
    q_hand: np.ndarray | None = None,
) -> None:
    """Sets the arm and hand positions in ``plant_context``, velocities zero.

    Args:
        scene: the scene whose plant owns ``plant_context``.
        plant_context: a context of ``scene.plant``.
        q_arm: (7,) arm joint angles, rad; default ``scene.nominal_q_arm``.
        q_hand: (4,) actuated hand joint angles (spread, F1, F2, F3), rad; default
            ``scene.nominal_q_hand``.  The coupled joints are set consistently
            (F2 spread = spread, distal = proximal / 3).

    Raises:
        ValueError: a configuration has the wrong shape or is not finite.
    """
    q_arm = scene.nominal_q_arm if q_arm is None else np.asarray(q_arm, dtype=float)
    q_hand = scene.nominal_q_hand if q_hand is None else np.asarray(q_hand, dtype=float)
    if q_arm.shape != (7,) or not np.all(np.isfinite(q_arm)):
        raise ValueError(f"q_arm: expected 7 finite joint angles, got {q_arm!r}")
    if q_hand.shape != (4,) or not np.all(np.isfinite(q_hand)):
        raise ValueError(f"q_hand: expected 4 finite joint angles, got {q_hand!r}")
    for joint, q in zip(scene.arm_joints, q_arm, strict=True):
        joint.set_angle(plant_context, q)
        joint.set_angular_rate(plant_context, 0.0)
    leader_q = dict(zip(HAND_ACTUATED_JOINT_NAMES, q_hand, strict=True))
    for joint, q in zip(scene.hand_actuated_joints, q_hand, strict=True):
        joint.set_angle(plant_context, q)
        joint.set_angular_rate(plant_context, 0.0)
    for joint in scene.hand_coupled_joints:
        leader, ratio = HAND_COUPLINGS[joint.name()]
        joint.set_angle(plant_context, ratio * leader_q[leader])
        joint.set_angular_rate(plant_context, 0.0)


def set_default_robot_configuration(
    scene: RobotScene,
    *,
    q_arm: np.ndarray | None = None,
    q_hand: np.ndarray | None = None,
) -> None:
    """Sets the plant's default arm and hand positions (used by every new context).

    Same arguments and checks as :func:`set_robot_configuration`.
    """
    context = scene.plant.CreateDefaultContext()
    set_robot_configuration(scene, context, q_arm=q_arm, q_hand=q_hand)
    for joint in scene.arm_joints + scene.hand_actuated_joints + scene.hand_coupled_joints:
        joint.set_default_angle(joint.get_angle(context))


def hand_coupling_matrix(scene: RobotScene) -> np.ndarray:
    """N (15 x 11): robot joint velocities from actuated ones, ``v_robot = N v_actuated``.

    Rows follow ``scene.robot_velocity_indices`` (arm, then the hand's joints in v order);
    columns the actuator order.  ``N.T @ tau`` maps joint torques on all robot joints onto the
    actuators with the same virtual work (used for gravity compensation through the couplings).
    """
    plant = scene.plant
    rows = {v: i for i, v in enumerate(scene.robot_velocity_indices)}
    N = np.zeros((len(rows), len(scene.actuated_joints)))
    for col, joint in enumerate(scene.actuated_joints):
        N[rows[joint.velocity_start()], col] = 1.0
    names = {j.name(): c for c, j in enumerate(scene.actuated_joints)}
    for follower, (leader, ratio) in HAND_COUPLINGS.items():
        joint = plant.GetJointByName(follower, scene.hand)
        N[rows[joint.velocity_start()], names[leader]] = ratio
    return N
