"""Imitation learning of sequences and primitives (the paper's future work): a sequence
skill's W_i, W_g and tau fitted to a demonstrated timeline, from compile's weights for the
demonstrated order, by gradient (Drake's AutoDiffXd through the activation dynamics) and
certified by the stage walk of ``drake-hds analyse skill``; a DMP fitted to a demonstrated
path.

- :mod:`~drake_hds.learning.demonstration`: the demonstration files (a YAML or CSV timeline,
  or a run's signals.npz) and the goal model of a timeline.
- :mod:`~drake_hds.learning.sequence`: the relations of the demonstrated order, the rollout,
  the fit and the certificate.
- :mod:`~drake_hds.learning.report`: the spec fragment, the JSON report and the figure.
- :mod:`~drake_hds.learning.primitive`: a DMP primitive fitted to a demonstrated path of a
  part's task coordinate (a CSV, or a run's plant state by forward kinematics).

Above :mod:`drake_hds.scenario` (a run's scene and signals), below the ``drake-hds`` command.
"""

from drake_hds.learning.demonstration import (
    ChildTimes,
    Demonstration,
    goal_distance,
    load_demonstration,
    write_timeline,
)
from drake_hds.learning.report import figure_sequence, format_sequence_fragment, sequence_report
from drake_hds.learning.sequence import (
    LearnedSequence,
    LearningRefusedError,
    derive_relations,
    learn_sequence,
)

__all__ = [
    "ChildTimes",
    "Demonstration",
    "LearnedSequence",
    "LearningRefusedError",
    "derive_relations",
    "figure_sequence",
    "format_sequence_fragment",
    "goal_distance",
    "learn_sequence",
    "load_demonstration",
    "sequence_report",
    "write_timeline",
]
