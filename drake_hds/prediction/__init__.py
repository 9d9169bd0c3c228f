"""Receding-horizon prediction of the cost of the current action flow (paper Section III-C).

:class:`Predictor` (a LeafSystem with a periodic update) runs a :class:`Lookahead`: its own
copy of the skill hierarchy, built by the same builder as the live one, driving a robot
model (:class:`KinematicRobot` by default), whose predicted collisions and joint-limit
proximity (:class:`PredictionCost`) make the predicted cost C that inhibits the active
skill (Eq. 11). :func:`AddPredictor` adds and wires one.
"""

from drake_hds.prediction.cost import PredictionCost, StepCost
from drake_hds.prediction.predictor import (
    ROBOT_MODELS,
    AddPredictor,
    Lookahead,
    Prediction,
    Predictor,
    PredictorConfig,
)
from drake_hds.prediction.robot_model import KinematicRobot

__all__ = [
    "ROBOT_MODELS",
    "AddPredictor",
    "KinematicRobot",
    "Lookahead",
    "Prediction",
    "PredictionCost",
    "Predictor",
    "PredictorConfig",
    "StepCost",
]
