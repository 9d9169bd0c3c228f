"""Neural activation dynamics (paper Section III): neuron math, the ActivationDynamics system,
fixed-point / bifurcation analysis and the stage walk of a skill (predicted order, margins)."""

from drake_hds.neural.activation_dynamics import (
    AGGREGATIONS,
    ActivationDynamics,
    ActivationDynamics_,
    ActivationDynamicsParams,
)
from drake_hds.neural.neuron import STIMULUS_TERM_NAMES, neuron_rate, sigmoid
from drake_hds.neural.skill_analysis import (
    CompetitionAnalysis,
    SequenceAnalysis,
    analyse_competition,
    analyse_skill,
    walk_sequence,
)

__all__ = [
    "AGGREGATIONS",
    "ActivationDynamics",
    "ActivationDynamicsParams",
    "ActivationDynamics_",
    "CompetitionAnalysis",
    "STIMULUS_TERM_NAMES",
    "SequenceAnalysis",
    "analyse_competition",
    "analyse_skill",
    "neuron_rate",
    "sigmoid",
    "walk_sequence",
]
