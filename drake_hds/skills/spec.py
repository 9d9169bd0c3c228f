"""The declarative skill spec: movement primitives, skills (activation dynamics) and the root.

A skill spec is a YAML file (``diagrams/*.yaml``) loaded into :class:`SkillSpec` with
:func:`load_skill_spec`. It lists

- ``primitives``: name -> :class:`PrimitiveSpec`, one neuron's worth of movement: one or more
  ``parts``, each a task coordinate (:class:`HandPositionInBook`, :class:`HandOrientationInBook`,
  :class:`HandHeightAboveTable`, :class:`HandPositionInTable`, :class:`HandOrientationInTable`,
  :class:`FingerJoints`) with a primitive config (the tagged configs of
  :mod:`drake_hds.primitives`). All parts of one primitive share its activation; e.g. Pre-Grasp
  is a position attractor plus an orientation attractor, both relative to the book.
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
from dataclasses import dataclass, field
from pathlib import Path

from drake_hds._yaml import load_typed
from drake_hds.errors import InputError
from drake_hds.neural import ActivationDynamicsParams
from drake_hds.primitives.config import (
    DmpConfig,
    FingersConfig,
    LinearAttractorConfig,
    OrientationAttractorConfig,
)

#: The BarrettHand's actuated joints: spread, then proximal flexion of F1, F2, F3.
DEFAULT_FINGER_JOINTS = ("bh_j11", "bh_j12", "bh_j22", "bh_j32")

#: Names of the situation signals a part's responsibility model may read (see
#: :class:`~drake_hds.skills.builder.BookSituation`).
SITUATIONS = ("book_up_axis", "book_position")

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*$")


# --------------------------------------------------------------------------------------------
# Task coordinates of a primitive part (tagged: ``coordinate: !HandPositionInBook {}``).


@dataclass
class HandPositionInBook:
    """y = p_BQ_B (3, m): the hand's grasp centre (offset by ``p_HQ_H``) in the book frame B.

    The paper's "XYZ Hand-Object" coordinate. The book's frame is at its centre, x along its
    0.17 m width (the spine on the -x side), y along its 0.03 m thickness, z along its 0.24 m
    height.
    """

    p_HQ_H: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class HandOrientationInBook:
    """y = quaternion (w, x, y, z) of R_RH: the hand frame's orientation in a reference frame R
    fixed to the book, R_BR = RollPitchYaw(``reference_rpy_deg``).

    Choose R at (or near) the goal orientation, so that the goal is near the identity
    (1, 0, 0, 0): the quaternion coordinate flips its sign at a half turn from R, which must
    not happen near the goal.
    """

    reference_rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class HandPositionInTable:
    """y = p_TQ_T (3, m): the hand's grasp centre (offset by ``p_HQ_H``) in the table-top
    frame T (origin on the top surface, axes as the world's)."""

    p_HQ_H: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class HandOrientationInTable:
    """y = quaternion (w, x, y, z) of R_RH: the hand frame's orientation in a reference frame R
    fixed to the table top T, R_TR = RollPitchYaw(``reference_rpy_deg``) (see
    :class:`HandOrientationInBook` for the choice of R)."""

    reference_rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class HandHeightAboveTable:
    """y = height (1, m) of the hand's grasp centre (offset by ``p_HQ_H``) above the table top.

    A coordinate the arm can move; lifting the book is moving the hand up while the fingers
    hold it.
    """

    p_HQ_H: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class FingerJoints:
    """y = angles (rad) of hand joints, by default the spread and the three proximal flexions."""

    joints: list[str] = field(default_factory=lambda: list(DEFAULT_FINGER_JOINTS))


CoordinateSpec = (
    HandPositionInBook
    | HandOrientationInBook
    | HandPositionInTable
    | HandOrientationInTable
    | HandHeightAboveTable
    | FingerJoints
)


# --------------------------------------------------------------------------------------------
# Primitive configs. The two finger primitives share FingersConfig's fields; the tag says which.


@dataclass
class FingersOpenConfig(FingersConfig):
    """:class:`~drake_hds.primitives.FingersOpenPrimitive` (FingersConfig's fields)."""


@dataclass
class FingersCloseConfig(FingersConfig):
    """:class:`~drake_hds.primitives.FingersClosePrimitive` (FingersConfig's fields); its g
    and p read the grasping force on the book."""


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
        situation: which situation signal a responsibility model with ``source: situation``
            reads: ``"book_up_axis"`` (the book's z axis in the world, 3) or
            ``"book_position"`` (the book's centre in the world, 3, m).
        task_gain: k (1/s) of this task in the Eq. 2 controller, a_y = -k (ydot - ydot_des);
            0 means the controller's default. A task that carries a load (Lift: the book's
            weight) needs a larger k, since its velocity lags by (load acceleration) / k.
    """

    name: str = ""
    coordinate: CoordinateSpec = field(default_factory=HandPositionInBook)
    primitive: PrimitiveConfig = field(default_factory=LinearAttractorConfig)
    situation: str = "book_up_axis"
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
        primitives: primitive name -> its parts.
        skills: skill name -> its activation dynamics.
        source: the file it was loaded from (set by :func:`load_skill_spec`; for messages).
    """

    root: str = ""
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
    quaternion = isinstance(c, (HandOrientationInBook, HandOrientationInTable))
    if quaternion != isinstance(p, OrientationAttractorConfig):
        expected = (
            "an !OrientationAttractorConfig for an orientation coordinate"
            if quaternion
            else "a position, height or joint primitive (not an !OrientationAttractorConfig) "
            "for a non-orientation coordinate"
        )
        _fail(where, f"{key}.primitive", f"expected {expected}, got !{type(p).__name__}")
    if isinstance(p, (FingersOpenConfig, FingersCloseConfig)) and not isinstance(c, FingerJoints):
        _fail(where, f"{key}.primitive", f"expected a !FingerJoints coordinate for "
              f"!{type(p).__name__}, got !{type(c).__name__}")
    size = {
        HandPositionInBook: 3, HandPositionInTable: 3, HandHeightAboveTable: 1,
        HandOrientationInBook: 4, HandOrientationInTable: 4,
    }.get(type(c))
    if isinstance(c, FingerJoints):
        size = len(c.joints)
        if not c.joints:
            _fail(where, f"{key}.coordinate.joints", "expected at least one joint name")
    for attr in ("p_HQ_H", "reference_rpy_deg"):
        value = getattr(c, attr, None)
        if value is not None and len(value) != 3:
            _fail(where, f"{key}.coordinate.{attr}", f"expected 3 numbers, got {value!r}")
    if len(p.goal) != size:
        _fail(where, f"{key}.primitive.goal",
              f"expected {size} numbers (the size of the !{type(c).__name__} coordinate), "
              f"got {len(p.goal)}")
    if part.situation not in SITUATIONS:
        _fail(where, f"{key}.situation", f"expected one of {list(SITUATIONS)}, "
              f"got {part.situation!r}")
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


def load_skill_spec(path: str | Path) -> SkillSpec:
    """Loads and validates a skill spec file.

    Raises:
        InputError: one line naming the file, the key and what was expected.
    """
    path = Path(path)
    spec = load_typed(SkillSpec, filename=path)
    if spec.source:
        raise InputError(f"{path}: source: unknown key (it is set by the loader)")
    spec = dataclasses.replace(spec, source=str(path))
    validate_skill_spec(spec)
    return spec


__all__ = [
    "CoordinateSpec",
    "DEFAULT_FINGER_JOINTS",
    "FingerJoints",
    "FingersCloseConfig",
    "FingersOpenConfig",
    "HandHeightAboveTable",
    "HandOrientationInBook",
    "HandOrientationInTable",
    "HandPositionInBook",
    "HandPositionInTable",
    "PrimitiveConfig",
    "PrimitivePart",
    "PrimitiveSpec",
    "SITUATIONS",
    "SkillEntry",
    "SkillSpec",
    "load_skill_spec",
    "validate_skill_spec",
]
