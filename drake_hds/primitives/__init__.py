"""Movement primitives with the extended interface (paper Section II), and their task coordinates.

- :class:`MovementPrimitive`: the interface (activation in; command, g, r, p out), one
  LeafSystem of one or more parts, each a law of :mod:`drake_hds.primitives.laws` whose
  equations are the kernels of :mod:`drake_hds.primitives.kernels` (compiled for float, run
  as written for AutoDiffXd and Expression).
- Single-part primitives from a config: :func:`LinearAttractorPrimitive` (the paper's
  experiments), :func:`OrientationAttractorPrimitive` (quaternion y, angular-velocity ydot),
  :func:`DmpPrimitive` (with :func:`fit_dmp`), :func:`FingersOpenPrimitive`,
  :func:`FingersClosePrimitive`; and the :class:`GraspForceSensor` Fingers Close reads.
- Task coordinates (:mod:`drake_hds.primitives.task_coordinates`): :class:`RelativePosition`,
  :class:`RelativeOrientation`, :class:`OrientationInReference`, the object-heading forms
  :class:`PositionInHeadingFrame` and :class:`OrientationInHeadingFrame`,
  :class:`JointPositions`, :class:`HeightAboveSurface`, :class:`HeightAboveTable`; every
  coordinate of a hierarchy at once in :class:`TaskKinematics`, one in
  :class:`TaskCoordinateSystem`.
- Configs: :class:`LinearAttractorConfig` (with an optional :class:`AvoidBox`),
  :class:`DmpConfig`, :class:`FingersConfig`, :class:`PredictionConfig` and the
  responsibility models.
"""

from drake_hds.primitives.config import (
    AvoidBox,
    ConstantResponsibility,
    DmpConfig,
    FingersConfig,
    GaussianMixtureResponsibility,
    LinearAttractorConfig,
    OrientationAttractorConfig,
    PredictionConfig,
    ReachResponsibility,
    ResponsibilityConfig,
    SigmoidResponsibility,
)
from drake_hds.primitives.dmp import fit_dmp
from drake_hds.primitives.hand import GraspForceSensor
from drake_hds.primitives.laws import (
    DmpLaw,
    FingersCloseLaw,
    LinearAttractorLaw,
    OrientationAttractorLaw,
    PartLaw,
)
from drake_hds.primitives.movement_primitive import (
    DmpPrimitive,
    FingersClosePrimitive,
    FingersOpenPrimitive,
    InputLayout,
    LinearAttractorPrimitive,
    MovementPrimitive,
    MovementPrimitive_,
    OrientationAttractorPrimitive,
    connect_task_state,
)
from drake_hds.primitives.task_coordinates import (
    HeightAboveSurface,
    HeightAboveTable,
    JointPositions,
    OrientationInHeadingFrame,
    OrientationInReference,
    PositionInHeadingFrame,
    RelativeOrientation,
    RelativePosition,
    TaskCoordinate,
    TaskCoordinateSystem,
    TaskKinematics,
)

__all__ = [
    "AvoidBox",
    "ConstantResponsibility",
    "DmpConfig",
    "DmpLaw",
    "DmpPrimitive",
    "FingersCloseLaw",
    "FingersClosePrimitive",
    "FingersConfig",
    "FingersOpenPrimitive",
    "GaussianMixtureResponsibility",
    "GraspForceSensor",
    "HeightAboveSurface",
    "HeightAboveTable",
    "InputLayout",
    "JointPositions",
    "LinearAttractorConfig",
    "LinearAttractorLaw",
    "LinearAttractorPrimitive",
    "MovementPrimitive",
    "MovementPrimitive_",
    "OrientationAttractorConfig",
    "OrientationAttractorLaw",
    "OrientationAttractorPrimitive",
    "OrientationInHeadingFrame",
    "OrientationInReference",
    "PartLaw",
    "PositionInHeadingFrame",
    "PredictionConfig",
    "RelativeOrientation",
    "RelativePosition",
    "ReachResponsibility",
    "ResponsibilityConfig",
    "SigmoidResponsibility",
    "TaskCoordinate",
    "TaskCoordinateSystem",
    "TaskKinematics",
    "connect_task_state",
    "fit_dmp",
]
