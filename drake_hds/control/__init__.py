"""Task-space inverse dynamics (paper Eq. 2): activation-weighted task commands to torques."""

from drake_hds.control.task_space_inverse_dynamics import (
    BLENDINGS,
    AddTaskSpaceController,
    MergedTaskSpaceInverseDynamics,
    TaskSpaceControllerConfig,
    TaskSpaceInverseDynamics,
    blending_weights,
)

__all__ = [
    "BLENDINGS",
    "AddTaskSpaceController",
    "MergedTaskSpaceInverseDynamics",
    "TaskSpaceControllerConfig",
    "TaskSpaceInverseDynamics",
    "blending_weights",
]
