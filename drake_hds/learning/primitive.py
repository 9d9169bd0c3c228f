"""Imitation of a primitive: a DMP fitted to a demonstrated task-space path.

``drake-hds learn primitive DEMO --coordinate PRIMITIVE.PART`` fits a discrete DMP
(:func:`~drake_hds.primitives.fit_dmp`) to the path of one part's task coordinate and writes a
spec fragment in which that part's primitive is the fitted ``!DmpConfig``, the other parts as
they are (a fragment's ``parts`` replaces the list whole):

- **CSV** (``.csv``): a header ``t,<name>,<name>,...`` and one row per sample, the time [s]
  then the coordinate's values in its units (3 for a position, 1 for a height, one per joint);
  lines starting with ``#`` are comments.
- **A run's signals.npz**: the coordinate computed from the logged plant state
  ``plant.state`` with the scene's MultibodyPlant (forward kinematics of the part's own task
  coordinate, e.g. the grasp centre relative to the object for ``Pre-Grasp.position``), over
  the first interval in which a child is on (``during``, by default the primitive itself;
  on above 0.6, off below 0.4), from the movement's onset (the last sample before the on
  at which the activation was below :data:`ONSET_LEVEL`, so that the path starts at rest, as
  a DMP does).

The DMP keeps the part's prediction and responsibility models and its ``goal_range`` where
the part's primitive has one; its goal is the demonstration's last sample (in the units of the
coordinate, e.g. relative to the object: where the demonstration ended relative to it).
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np

from drake_hds.errors import InputError
from drake_hds.learning.demonstration import OFF_LEVEL, ON_LEVEL
from drake_hds.outputs.events import hysteresis_events
from drake_hds.primitives import fit_dmp
from drake_hds.primitives.config import DmpConfig, OrientationAttractorConfig
from drake_hds.skills.spec import PrimitivePart, PrimitiveSpec, SkillSpec

#: The activation below which a primitive is at rest: a signals.npz demonstration starts
#: at the last sample below it before the on event.
ONSET_LEVEL = 0.05
#: Default number of basis functions per dimension.
DEFAULT_BASIS = 30


def find_part(spec: SkillSpec, coordinate: str, *, key: str = "--coordinate"
              ) -> tuple[str, int, PrimitivePart]:
    """(primitive, part index, part) of ``"<primitive>.<part>"`` in ``spec``.

    Raises:
        InputError: naming ``key`` and the names there are, for an unknown primitive or
            part, or a part whose coordinate a DMP cannot drive (an orientation).
    """
    name, _, part_name = coordinate.rpartition(".")
    if name not in spec.primitives:
        raise InputError(f"{key} {coordinate}: expected <primitive>.<part> of {spec.source}, "
                         f"primitives {sorted(spec.primitives)}")
    parts = spec.primitives[name].parts
    for k, part in enumerate(parts):
        if part.name == part_name:
            if isinstance(part.primitive, OrientationAttractorConfig):
                raise InputError(f"{key} {coordinate}: an orientation coordinate; a DMP drives "
                                 f"a position, height or joint coordinate")
            return name, k, part
    raise InputError(f"{key} {coordinate}: {name} has the parts {[p.name for p in parts]}")


def read_csv_path(path: Path, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(times (T,), values (T, size)) of a CSV demonstration (module docstring)."""
    where = str(path)
    try:
        lines = [line for line in path.read_text().splitlines()
                 if line.strip() and not line.lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{where}: cannot read the demonstration ({e})") from None
    rows = list(csv.reader(lines))
    if not rows or rows[0][:1] != ["t"] or len(rows[0]) != size + 1:
        raise InputError(f"{where}: line 1: expected a header t and {size} column"
                         f"{'s' if size > 1 else ''} (the coordinate's values), got "
                         f"{','.join(rows[0]) if rows else 'nothing'!r}")
    try:
        data = np.array([[float(x) for x in row] for row in rows[1:]])
    except ValueError as e:
        raise InputError(f"{where}: expected numbers in every row ({e})") from None
    if data.ndim != 2 or data.shape[0] < 3 or data.shape[1] != size + 1:
        raise InputError(f"{where}: expected at least 3 rows of {size + 1} numbers")
    if not np.all(np.diff(data[:, 0]) > 0):
        raise InputError(f"{where}: t: expected increasing times")
    return data[:, 0], data[:, 1:]


def read_signals_path(path: Path, spec: SkillSpec, primitive: str, part: PrimitivePart, *,
                      scene: str, during: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of the part's coordinate over the interval in which ``during`` (by
    default ``primitive``) is first on in a run's signals.npz, by forward kinematics of its
    ``plant.state`` in the scene ``scene``."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_hds.robot import add_robot_scene
    from drake_hds.skills.build import make_coordinate

    where = str(path)
    try:
        data = np.load(path)
    except (OSError, ValueError) as e:
        raise InputError(f"{where}: cannot read the signals ({e})") from None
    child = during or primitive
    for key in ("t", "plant.state", f"{child}.activation"):
        if key not in data.files:
            raise InputError(f"{where}: {key}: expected the signal in a run's signals.npz")
    t = np.asarray(data["t"], dtype=float)
    events = hysteresis_events(t, data[f"{child}.activation"], on=ON_LEVEL, off=OFF_LEVEL)
    if not events["on"]:
        raise InputError(f"{where}: {child}.activation: {child} never comes on in the run")
    on = events["on"][0]
    end = next((x for x in events["off"] if x > on), float(t[-1]))
    # From the movement's onset: the last sample before the on event at which the
    # activation was still at rest (below ONSET_LEVEL), so that the path starts at rest, as
    # a DMP does.
    activation = np.asarray(data[f"{child}.activation"], dtype=float)
    rest = np.flatnonzero((t < on) & (activation < ONSET_LEVEL))
    start = float(t[rest[-1]]) if rest.size else float(t[0])
    window = (t >= start) & (t <= end)
    builder = DiagramBuilder()
    robot = add_robot_scene(builder, scene=scene)
    plant = robot.plant
    state = np.asarray(data["plant.state"], dtype=float)
    if state.shape[0] != plant.num_multibody_states():
        raise InputError(f"{where}: plant.state: expected {plant.num_multibody_states()} rows "
                         f"(the state of the scene {scene}), got {state.shape[0]}")
    coordinate = make_coordinate(robot, f"{primitive}.{part.name}", part,
                                 f"{spec.source}: primitives.{primitive}")
    context = plant.CreateDefaultContext()
    values = []
    for x in state[:, window].T:
        plant.SetPositionsAndVelocities(context, x)
        values.append(np.asarray(coordinate.CalcY(plant, context), dtype=float))
    return t[window] - t[window][0], np.array(values)


def learn_primitive(times, values, part: PrimitivePart, *, name: str,
                    num_basis: int = DEFAULT_BASIS) -> DmpConfig:
    """The DMP of a demonstrated path, with the part's prediction and responsibility models
    and goal range."""
    old = part.primitive
    try:
        return fit_dmp(times, values, num_basis=num_basis, name=name,
                       goal_range=float(getattr(old, "goal_range", 1.0)),
                       prediction=getattr(old, "prediction", None),
                       responsibility=getattr(old, "responsibility", None))
    except ValueError as e:
        raise InputError(f"the demonstration: {e}") from None


def format_primitive_fragment(spec: SkillSpec, primitive: str, index: int, dmp: DmpConfig, *,
                              source: str = "") -> str:
    """The spec fragment ``primitives: {<primitive>: {parts: [...]}}`` with part ``index``'s
    primitive replaced by ``dmp``."""
    from pydrake.common.yaml import yaml_dump_typed

    parts = list(spec.primitives[primitive].parts)
    parts[index] = dataclasses.replace(parts[index], primitive=dmp)
    text = yaml_dump_typed(SkillSpec(primitives={primitive: PrimitiveSpec(parts=parts)}))
    body = text[text.index("primitives:"):text.index("\nskills:")]
    header = (f"# {primitive}.{parts[index].name} as a DMP fitted by `drake-hds learn "
              f"primitive` to {source or 'a demonstration'} ({dmp.duration:.3f} s, "
              f"{len(dmp.weights[0])} basis functions per dimension); the other parts as in "
              f"{spec.source}.\n")
    return header + body + "\n"


__all__ = [
    "DEFAULT_BASIS",
    "ONSET_LEVEL",
    "find_part",
    "format_primitive_fragment",
    "learn_primitive",
    "read_csv_path",
    "read_signals_path",
]
