"""Movement primitives with the extended interface (paper Section II), and their task coordinates.

- :class:`MovementPrimitive`: the interface (activation in; task command, g, r, p, y_hat out).
- :class:`LinearAttractorPrimitive`: saturated linear attractor (the paper's experiments), and
  :class:`OrientationAttractorPrimitive` for orientations (quaternion y, angular-velocity ydot).
- :class:`DmpPrimitive` and :func:`fit_dmp`: discrete dynamic movement primitive.
- :class:`FingersOpenPrimitive`, :class:`FingersClosePrimitive`, :class:`GraspForceSensor`.
- Configs: :class:`LinearAttractorConfig`, :class:`DmpConfig`, :class:`FingersConfig`,
  :class:`PredictionConfig` and the responsibility models.
"""

from drake_hds.primitives.attractor import LinearAttractorPrimitive, OrientationAttractorPrimitive
from drake_hds.primitives.config import (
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
from drake_hds.primitives.movement_primitive import MovementPrimitive, connect_task_state

__all__ = [
    "ConstantResponsibility",
    "DmpConfig",
    "DmpPrimitive",
    "FingersClosePrimitive",
    "FingersConfig",
    "FingersOpenPrimitive",
    "GaussianMixtureResponsibility",
    "GraspForceSensor",
    "LinearAttractorConfig",
    "LinearAttractorPrimitive",
    "MovementPrimitive",
    "OrientationAttractorConfig",
    "OrientationAttractorPrimitive",
    "PredictionConfig",
    "ResponsibilityConfig",
    "SigmoidResponsibility",
    "connect_task_state",
    "fit_dmp",
]
