"""Neural activation dynamics (paper Section III): neuron math, the ActivationDynamics system
and the fixed-point / bifurcation analysis of a neuron and of a network.

The stage walk of a skill (its predicted order and margins) builds on this analysis and is
:mod:`drake_hds.skills.analysis`, beside the compile that certifies weights with it."""

from drake_hds.neural.activation_dynamics import (
    AGGREGATIONS,
    ActivationDynamics,
    ActivationDynamics_,
    ActivationDynamicsParams,
)
from drake_hds.neural.neuron import STIMULUS_TERM_NAMES, neuron_rate, sigmoid

__all__ = [
    "AGGREGATIONS",
    "ActivationDynamics",
    "ActivationDynamicsParams",
    "ActivationDynamics_",
    "STIMULUS_TERM_NAMES",
    "neuron_rate",
    "sigmoid",
]
