"""Movement primitives with the extended interface (paper Section II), and their task coordinates.

- :class:`MovementPrimitive`: the interface (activation in; task command, g, r, p, y_hat out);
  :meth:`MovementPrimitive.MakeSymbolicSystem` gives the same equations as a C++
  SymbolicVectorSystem (:class:`SymbolicPrimitive`), and :func:`activation_or` is the OR of
  the activations of several parents.
- :class:`LinearAttractorPrimitive`: saturated linear attractor (the paper's experiments), and
  :class:`OrientationAttractorPrimitive` for orientations (quaternion y, angular-velocity ydot).
- :class:`DmpPrimitive` and :func:`fit_dmp`: discrete dynamic movement primitive.
- :class:`FingersOpenPrimitive`, :class:`FingersClosePrimitive`, :class:`GraspForceSensor`.
- Task coordinates (:mod:`drake_hds.primitives.task_coordinates`): :class:`RelativePosition`,
  :class:`RelativeOrientation`, :class:`OrientationInReference`, the object-heading forms
  :class:`PositionInHeadingFrame` and :class:`OrientationInHeadingFrame`,
  :class:`JointPositions`, :class:`HeightAboveSurface`, :class:`HeightAboveTable`, and
  :class:`TaskCoordinateSystem` with outputs ``y`` and ``ydot``.
- Configs: :class:`LinearAttractorConfig` (with an optional :class:`AvoidBox`),
  :class:`DmpConfig`, :class:`FingersConfig`, :class:`PredictionConfig` and the
  responsibility models.
"""

from drake_hds.primitives.attractor import LinearAttractorPrimitive, OrientationAttractorPrimitive
from drake_hds.primitives.config import (
    AvoidBox,
    ConstantResponsibility,
    DmpConfig,
    FingersConfig,
    GaussianMixtureResponsibility,
    LinearAttractorConfig,
    OrientationAttractorConfig,
    PredictionConfig,
    ResponsibilityConfig,
    SigmoidResponsibility,
)
from drake_hds.primitives.dmp import DmpPrimitive, fit_dmp
from drake_hds.primitives.hand import (
    FingersClosePrimitive,
    FingersOpenPrimitive,
    GraspForceSensor,
)
from drake_hds.primitives.movement_primitive import (
    MovementPrimitive,
    PrimitiveEquations,
    SymbolicPrimitive,
    activation_or,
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
)

__all__ = [
    "AvoidBox",
    "ConstantResponsibility",
    "DmpConfig",
    "DmpPrimitive",
    "FingersClosePrimitive",
    "FingersConfig",
    "FingersOpenPrimitive",
    "GaussianMixtureResponsibility",
    "GraspForceSensor",
    "HeightAboveSurface",
    "HeightAboveTable",
    "JointPositions",
    "LinearAttractorConfig",
    "LinearAttractorPrimitive",
    "MovementPrimitive",
    "OrientationAttractorConfig",
    "OrientationAttractorPrimitive",
    "OrientationInHeadingFrame",
    "OrientationInReference",
    "PositionInHeadingFrame",
    "PredictionConfig",
    "RelativeOrientation",
    "RelativePosition",
    "ResponsibilityConfig",
    "SigmoidResponsibility",
    "PrimitiveEquations",
    "SymbolicPrimitive",
    "TaskCoordinate",
    "TaskCoordinateSystem",
    "activation_or",
    "connect_task_state",
    "fit_dmp",
]
