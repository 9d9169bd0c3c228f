"""Neural activation dynamics (paper Section III): neuron math, the ActivationDynamics system
and fixed-point / bifurcation analysis."""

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
