"""The declarative skill spec: movement primitives, skills (activation dynamics) and the root.

A skill spec is a YAML file (``diagrams/*.yaml``) loaded into :class:`SkillSpec` with
:func:`load_skill_spec`. It lists

- ``primitives``: name -> :class:`PrimitiveSpec`, one neuron's worth of movement: one or more
  ``parts``, each a task coordinate on frames of the plant, named "<model>::<frame>"
  (:class:`RelativePosition`, :class:`RelativeOrientation`, :class:`HeightAbove`,
  :class:`JointPositions`) with a primitive config (the tagged configs of
  :mod:`drake_hds.primitives`) and, where its responsibility reads one, a :class:`Situation`.
  All parts of one primitive share its activation; e.g. Pre-Grasp is a position attractor
  plus an orientation attractor, both relative to the object.
- ``skills``: name -> :class:`SkillEntry`, the parameters of one activation dynamics (AD) over
  its ``children`` (primitive or skill names, in neuron order: the rows and columns of W_i and
  W_g).
- ``root``: the skill whose ``activation`` input the caller drives (the Grasp Box).

How signals combine (also in :mod:`drake_hds.skills.builder`):

- A primitive with several parts reports to its parents g = max over its parts (it has reached
  its goal when every part has), r = min over its parts (it is responsible only where every part
  is) and p = max over its parts (any part that does not move as predicted is an error).
- A primitive or skill that several skills list as a child receives the probabilistic OR of
  its parents' activations, a = 1 - prod_k (1 - a_k): it equals a_k when only parent k is
  active (the others at 0), never exceeds 1, and is 1 as soon as one parent is fully active.

Validation (:func:`validate_skill_spec`) raises one :class:`~drake_hds.errors.InputError`
naming the file, the key and what was expected for: unknown keys and wrong types (through
:func:`drake_hds._yaml.load_typed`), NaN weights, unknown children, W_i / W_g of the wrong
shape, a W_i diagonal that is not w0, names that repeat or are not identifiers, a cycle of
skills, a primitive or skill that no skill uses (an error: a spec with dead entries is almost
always a typo), a root that is not a skill, and invalid primitive configs.
"""


import dataclasses
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from drake_hds._yaml import apply_overrides, load_typed
from drake_hds.errors import InputError
from drake_hds.neural import ActivationDynamicsParams
from drake_hds.primitives.config import (
    DmpConfig,
    FingersConfig,
    LinearAttractorConfig,
    OrientationAttractorConfig,
)

#: The BarrettHand's actuated joints: spread, then proximal flexion of F1, F2, F3.
DEFAULT_FINGER_JOINTS = ("hand::bh_j11", "hand::bh_j12", "hand::bh_j22", "hand::bh_j32")

#: The signals a situation gives for its body (see
#: :class:`~drake_hds.skills.builder.BodySituation`).
SITUATION_SIGNALS = ("position", "up_axis")

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*$")


# --------------------------------------------------------------------------------------------
# Task coordinates of a primitive part (tagged: ``coordinate: !RelativePosition {...}``).
# Frames, bodies and joints are named "<model instance>::<name>" in the plant, for example
# "hand::bh_grasp_frame", "book::book" (a body's frame has the body's name) or
# "table::table_top"; the builder checks each one against the plant.


@dataclass
class RelativePosition:
    """y (3, m): a point Q of ``frame`` (offset ``p_FQ_F`` in it) relative to ``relative_to``.

    The paper's "XYZ Hand-Object" coordinate: the hand's grasp centre relative to the object.
    ``axes`` and ``origin`` say how it is measured:

    - ``axes: frame`` (default): expressed in the axes of ``relative_to``, from its origin
      (``origin`` must be ``frame``): p_AQ_A.
    - ``axes: heading``: in the object's heading frame, z up (the world's) and x the
      horizontal direction of the object's x axis; "above", "in front of" and "beside" keep
      their meaning when the object tips over or turns.
    - ``axes: across``: as heading, but x across the object's narrowest horizontal extent
      (its box's), signed so that y points towards the frame ``facing`` (the robot's base,
      say): a hand closing along x takes a book across its thickness when it stands and
      across its width when it lies flat.
    - ``axes: world``: in the world's axes.

    and, with heading, across or world axes, ``origin: frame`` (the object frame's origin) or
    ``origin: top`` (its origin raised to the top of the body's box collision geometry,
    whichever face is up).
    """

    frame: str = ""
    relative_to: str = ""
    p_FQ_F: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    axes: str = "frame"
    origin: str = "frame"
    facing: str = ""


@dataclass
class RelativeOrientation:
    """y = quaternion (w, x, y, z) of R_RF: the orientation of ``frame`` in a reference frame R
    fixed to ``relative_to`` (``axes: frame``) or to its heading frame (``axes: heading`` or
    ``across``, with ``facing``; see :class:`RelativePosition`), rotated by
    R_AR = RollPitchYaw(``reference_rpy_deg``).

    Choose R at (or near) the goal orientation, so that the goal is near the identity
    (1, 0, 0, 0): the quaternion coordinate flips its sign at a half turn from R, which must
    not happen near the goal.
    """

    frame: str = ""
    relative_to: str = ""
    axes: str = "frame"
    reference_rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    facing: str = ""


@dataclass
class HeightAbove:
    """y = height (1, m) of a point Q of ``frame`` (offset ``p_FQ_F``) above the plane z = 0
    of the frame ``surface`` (for example "table::table_top")."""

    frame: str = ""
    surface: str = ""
    p_FQ_F: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class JointPositions:
    """y = angles (rad) of actuated hand joints, by default the spread and the three proximal
    flexions of the BarrettHand."""

    joints: list[str] = field(default_factory=lambda: list(DEFAULT_FINGER_JOINTS))


CoordinateSpec = RelativePosition | RelativeOrientation | HeightAbove | JointPositions

#: The sizes of y per coordinate kind (JointPositions: one per joint).
_COORDINATE_SIZES = {RelativePosition: 3, RelativeOrientation: 4, HeightAbove: 1}


@dataclass
class Situation:
    """A situation signal that a responsibility model reads: ``signal`` of the body ``body``.

    ``position``: the body frame's origin in the world (3, m). ``up_axis``: the body frame's z
    axis in the world (3): (0, 0, 1) when it points up.
    """

    body: str = ""
    signal: str = "position"


# --------------------------------------------------------------------------------------------
# Primitive configs. The two finger primitives share FingersConfig's fields; the tag says which.


@dataclass
class FingersOpenConfig(FingersConfig):
    """:class:`~drake_hds.primitives.FingersOpenPrimitive` (FingersConfig's fields)."""


@dataclass
class FingersCloseConfig(FingersConfig):
    """:class:`~drake_hds.primitives.FingersClosePrimitive` (FingersConfig's fields); its g
    and p read the grasping force of the fingers on the body ``grasped_body``
    ("<model>::<body>")."""

    grasped_body: str = ""


PrimitiveConfig = (
    LinearAttractorConfig
    | OrientationAttractorConfig
    | DmpConfig
    | FingersOpenConfig
    | FingersCloseConfig
)


@dataclass
class PrimitivePart:
    """One controller task of a primitive: a task coordinate and the primitive acting on it.

    Attributes:
        name: the part's name; the MP system and its task coordinate are named
            ``"<primitive>.<part>"`` (the config's own ``name`` is replaced by that).
        coordinate: the task coordinate (tagged).
        primitive: the primitive config (tagged); its kind must fit the coordinate (a
            quaternion coordinate takes an OrientationAttractorConfig, a finger coordinate a
            Fingers*Config or an attractor, the others a LinearAttractorConfig or DmpConfig).
        situation: the situation signal that a responsibility model with
            ``source: situation`` reads (null for a model that reads none).
        task_gain: k (1/s) of this task in the Eq. 2 controller, a_y = -k (ydot - ydot_des);
            0 means the controller's default. A task that carries a load (Lift: the book's
            weight) needs a larger k, since its velocity lags by (load acceleration) / k.
    """

    name: str = ""
    coordinate: CoordinateSpec = field(default_factory=RelativePosition)
    primitive: PrimitiveConfig = field(default_factory=LinearAttractorConfig)
    situation: Situation | None = None
    task_gain: float = 0.0


@dataclass
class PrimitiveSpec:
    """A movement primitive of the hierarchy: one neuron, one or more parts (tasks)."""

    parts: list[PrimitivePart] = field(default_factory=list)


#: One skill: an activation dynamics over its ``children`` (primitive or skill names, in neuron
#: order), with every field of :class:`~drake_hds.neural.ActivationDynamicsParams`.
SkillEntry = ActivationDynamicsParams


@dataclass
class SkillSpec:
    """A skill hierarchy (paper Fig. 3). See the module docstring.

    Attributes:
        root: the top skill, whose activation the caller drives.
        target: the model name of the scene's object that the skill acts on (what a
            scenario's summary reports as lifted, dropped or off the table, and what a
            disturbance pushes unless it names a body); "" (the default): the scene's only
            object.
        primitives: primitive name -> its parts.
        skills: skill name -> its activation dynamics.
        source: the file it was loaded from (set by :func:`load_skill_spec`; for messages).
    """

    root: str = ""
    target: str = ""
    primitives: dict[str, PrimitiveSpec] = field(default_factory=dict)
    skills: dict[str, SkillEntry] = field(default_factory=dict)
    source: str = ""

    def parents(self) -> dict[str, list[str]]:
        """child name -> the skills that list it, in the order of ``skills``."""
        result: dict[str, list[str]] = {}
        for name, skill in self.skills.items():
            for child in skill.children:
                result.setdefault(child, []).append(name)
        return result

    def skill_order(self) -> list[str]:
        """Skills from the root down, each after every one of its parents (a topological
        order of the hierarchy)."""
        parents = self.parents()
        order: list[str] = []
        placed: set[str] = set()
        pending = list(self.skills)
        while pending:
            for name in pending:
                if all(p in placed for p in parents.get(name, [])):
                    order.append(name)
                    placed.add(name)
                    pending.remove(name)
                    break
            else:  # pragma: no cover - validate_skill_spec rejects cycles first.
                raise InputError(f"{self.source}: skills: a cycle among {pending}")
        return order


def _fail(where: str, key: str, message: str) -> None:
    raise InputError(f"{where}: {key}: {message}")


def _find_cycle(spec: SkillSpec) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(name: str) -> list[str] | None:
        state[name] = 1
        stack.append(name)
        for child in spec.skills[name].children:
            if child not in spec.skills:
                continue
            if state.get(child) == 1:
                return stack[stack.index(child) :] + [child]
            if child not in state:
                found = visit(child)
                if found:
                    return found
        stack.pop()
        state[name] = 2
        return None

    for name in spec.skills:
        if name not in state:
            found = visit(name)
            if found:
                return found
    return None


def _check_part_kind(where: str, key: str, part: PrimitivePart) -> None:
    c, p = part.coordinate, part.primitive
    quaternion = isinstance(c, RelativeOrientation)
    if quaternion != isinstance(p, OrientationAttractorConfig):
        expected = (
            "an !OrientationAttractorConfig for an orientation coordinate"
            if quaternion
            else "a position, height or joint primitive (not an !OrientationAttractorConfig) "
            "for a non-orientation coordinate"
        )
        _fail(where, f"{key}.primitive", f"expected {expected}, got !{type(p).__name__}")
    if isinstance(p, (FingersOpenConfig, FingersCloseConfig)) and not isinstance(
        c, JointPositions
    ):
        _fail(where, f"{key}.primitive", f"expected a !JointPositions coordinate for "
              f"!{type(p).__name__}, got !{type(c).__name__}")
    if isinstance(p, FingersCloseConfig) and not p.grasped_body:
        _fail(where, f"{key}.primitive.grasped_body",
              "expected the body the fingers grasp, '<model>::<body>'")
    if isinstance(c, JointPositions):
        size = len(c.joints)
        if not c.joints:
            _fail(where, f"{key}.coordinate.joints", "expected at least one joint name")
    else:
        size = _COORDINATE_SIZES[type(c)]
        for attr in ("frame", "relative_to", "surface"):
            if hasattr(c, attr) and not getattr(c, attr):
                _fail(where, f"{key}.coordinate.{attr}", "expected a frame '<model>::<frame>'")
    if isinstance(c, RelativePosition):
        if c.axes not in ("frame", "heading", "across", "world"):
            _fail(where, f"{key}.coordinate.axes",
                  f"expected 'frame', 'heading', 'across' or 'world', got {c.axes!r}")
        if c.origin not in ("frame", "top"):
            _fail(where, f"{key}.coordinate.origin", f"expected 'frame' or 'top', got {c.origin!r}")
        if c.axes == "frame" and c.origin != "frame":
            _fail(where, f"{key}.coordinate.origin",
                  "expected 'frame' with axes 'frame' (a raised origin needs heading or world "
                  "axes)")
    if isinstance(c, RelativeOrientation) and c.axes not in ("frame", "heading", "across"):
        _fail(where, f"{key}.coordinate.axes",
              f"expected 'frame', 'heading' or 'across', got {c.axes!r}")
    if isinstance(c, (RelativePosition, RelativeOrientation)):
        if (c.axes == "across") != bool(c.facing):
            _fail(where, f"{key}.coordinate.facing",
                  "expected a frame '<model>::<frame>' with axes 'across' (and only then), got "
                  f"{c.facing!r}")
    for attr in ("p_FQ_F", "reference_rpy_deg"):
        value = getattr(c, attr, None)
        if value is not None and len(value) != 3:
            _fail(where, f"{key}.coordinate.{attr}", f"expected 3 numbers, got {value!r}")
    if len(p.goal) != size:
        _fail(where, f"{key}.primitive.goal",
              f"expected {size} numbers (the size of the !{type(c).__name__} coordinate), "
              f"got {len(p.goal)}")
    reads_situation = getattr(p.responsibility, "source", None) == "situation" and (
        p.responsibility.situation_size() > 0
    )
    if reads_situation and part.situation is None:
        _fail(where, f"{key}.situation", "expected {body: '<model>::<body>', signal: ...} for "
              f"the responsibility model !{type(p.responsibility).__name__}, got none")
    if part.situation is not None:
        if not part.situation.body:
            _fail(where, f"{key}.situation.body", "expected a body '<model>::<body>'")
        if part.situation.signal not in SITUATION_SIGNALS:
            _fail(where, f"{key}.situation.signal", f"expected one of {list(SITUATION_SIGNALS)}, "
                  f"got {part.situation.signal!r}")
    if not part.task_gain >= 0.0:
        _fail(where, f"{key}.task_gain", f"expected a gain >= 0 (0: the controller's "
              f"default), got {part.task_gain!r}")
    try:
        p.validate(f"{key}.primitive")
    except ValueError as e:
        raise InputError(f"{where}: {e}") from None


def validate_skill_spec(spec: SkillSpec) -> None:
    """Checks the hierarchy; raises InputError("<file>: <key>: ...") at the first problem."""
    where = spec.source or "<skill spec>"
    if not spec.skills:
        _fail(where, "skills", "expected at least one skill")
    for kind, names in (("primitives", spec.primitives), ("skills", spec.skills)):
        for name in names:
            if not isinstance(name, str) or not _NAME.match(name):
                _fail(where, f"{kind}.{name}", "expected a name of letters, digits, '-' and "
                      "'_' that starts with a letter")
    both = sorted(set(spec.primitives) & set(spec.skills))
    if both:
        _fail(where, f"skills.{both[0]}", "expected a name that is not also a primitive's")
    if spec.root not in spec.skills:
        _fail(where, "root", f"expected one of the skills {sorted(spec.skills)}, "
              f"got {spec.root!r}")
    for name, primitive in spec.primitives.items():
        if not primitive.parts:
            _fail(where, f"primitives.{name}.parts", "expected at least one part")
        seen: set[str] = set()
        for k, part in enumerate(primitive.parts):
            key = f"primitives.{name}.parts[{k}]"
            if not _NAME.match(part.name or ""):
                _fail(where, f"{key}.name", f"expected a name of letters, digits, '-' and '_' "
                      f"that starts with a letter, got {part.name!r}")
            if part.name in seen:
                _fail(where, f"{key}.name", f"expected a name unique within {name}, "
                      f"{part.name!r} repeats")
            seen.add(part.name)
            _check_part_kind(where, key, part)
    known = set(spec.primitives) | set(spec.skills)
    for name, skill in spec.skills.items():
        for k, child in enumerate(skill.children):
            if child not in known:
                _fail(where, f"skills.{name}.children[{k}]",
                      f"unknown primitive or skill {child!r} (expected one of {sorted(known)})")
        if spec.root in skill.children:
            _fail(where, f"skills.{name}.children", f"the root {spec.root!r} cannot be a child")
        try:
            skill.validated()
        except ValueError as e:
            message = str(e).replace("ActivationDynamicsParams.", "")
            raise InputError(f"{where}: skills.{name}.{message}") from None
    cycle = _find_cycle(spec)
    if cycle:
        _fail(where, "skills", f"expected a hierarchy without cycles, got {' -> '.join(cycle)}")
    used = {spec.root} | {c for s in spec.skills.values() for c in s.children}
    for kind, names in (("primitives", spec.primitives), ("skills", spec.skills)):
        for name in names:
            if name not in used:
                _fail(where, f"{kind}.{name}", "not used by any skill (list it among a "
                      "skill's children, or remove it)")


#: The top-level keys a spec fragment may have.
FRAGMENT_KEYS = ("skills", "primitives")


def _check_fragment(path: Path) -> None:
    """Raises InputError naming ``path`` and the key unless the fragment's top level is
    ``skills:`` and/or ``primitives:``, each a mapping of names to mappings."""
    from pydrake.common.yaml import yaml_load_data

    try:
        data = yaml_load_data(path.read_text())
    except OSError as e:
        raise InputError(f"{path}: cannot read the fragment ({e.strerror})") from None
    except Exception as e:  # the YAML parser's own error types
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"{path}: not valid YAML ({first})") from None
    if not isinstance(data, dict) or not data:
        raise InputError(f"{path}: expected a spec fragment, a mapping with skills and/or "
                         f"primitives, got {str(data)[:40]!r}")
    for key, entries in data.items():
        if key not in FRAGMENT_KEYS:
            raise InputError(f"{path}: {key}: unknown key (a spec fragment has only skills "
                             f"and primitives; root and target are set in the spec itself)")
        if not isinstance(entries, dict):
            raise InputError(f"{path}: {key}: expected a mapping of names to entries, got "
                             f"{str(entries)[:40]!r}")
        for name, entry in entries.items():
            if not isinstance(entry, dict):
                raise InputError(f"{path}: {key}.{name}: expected a mapping of the entry's "
                                 f"keys, got {str(entry)[:40]!r}")


def merge_fragment(spec: SkillSpec, path: str | Path) -> SkillSpec:
    """``spec`` with the spec fragment at ``path`` merged over it, entry by entry.

    A fragment is a partial spec with top-level ``skills:`` and/or ``primitives:``
    (``skills: {Frontal: {W_i: ..., tau: [0.2]}}``): each ``skills.<name>`` or
    ``primitives.<name>`` mapping replaces the keys it names in that entry (a list, such as
    ``W_i`` or ``parts``, is replaced whole) and keeps the others; a name the spec does not
    have adds an entry. Written by ``drake-hds compile`` and ``drake-hds learn``. The
    result is not validated (:func:`load_skill_spec` does that once every layer is on).

    Raises:
        InputError: naming the fragment file and the key, for other top-level keys, an
            entry that is not a mapping, an unknown key or a value of the wrong type.
    """
    path = Path(path)
    _check_fragment(path)
    return load_typed(SkillSpec, filename=path, defaults=spec)


def load_skill_spec(path: str | Path, overrides: Sequence[str] = (),
                    fragments: Sequence[str | Path] = ()) -> SkillSpec:
    """Loads and validates a skill spec file, with spec fragments (:func:`merge_fragment`)
    merged over it in order and then ``dotted.key=value`` overrides layered on top (as a
    scenario's ``--set``: ``skills.Frontal.w_p=0``), each checked as in the file.

    Raises:
        InputError: one line naming the file (or the fragment, or the override, as ``--set
            spec.<its text>``), the key and what was expected. A spec that is invalid only
            once merged names its key and the fragments and overrides that it was loaded
            with.
    """
    path = Path(path)
    spec = load_typed(SkillSpec, filename=path)
    for fragment in fragments:
        spec = merge_fragment(spec, fragment)
    spec = apply_overrides(spec, list(overrides), prefix="spec.")
    if spec.source:
        raise InputError(f"{path}: source: unknown key (it is set by the loader)")
    spec = dataclasses.replace(spec, source=str(path))
    try:
        validate_skill_spec(spec)
    except InputError as e:
        layers = [f"the fragment {f}" for f in fragments]
        if overrides:
            layers.append(f"--set {', '.join('spec.' + o for o in overrides)}")
        if not layers:
            raise
        raise InputError(f"{e} (with {' and '.join(layers)})") from None
    return spec


__all__ = [
    "CoordinateSpec",
    "DEFAULT_FINGER_JOINTS",
    "FRAGMENT_KEYS",
    "FingersCloseConfig",
    "FingersOpenConfig",
    "HeightAbove",
    "JointPositions",
    "PrimitiveConfig",
    "PrimitivePart",
    "PrimitiveSpec",
    "RelativeOrientation",
    "RelativePosition",
    "SITUATION_SIGNALS",
    "Situation",
    "SkillEntry",
    "SkillSpec",
    "load_skill_spec",
    "merge_fragment",
    "validate_skill_spec",
]
