"""The arm's reach, measured on its kinematics: how far a tool frame gets from the shoulder."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

#: Starts of the local search in :func:`measure_reach` (the first is the plant's default).
REACH_STARTS = 8


@dataclass(frozen=True)
class Reach:
    """Where the arm reaches: every point within ``radius`` of ``center`` is at most as far
    from the shoulder as the tool gets.

    Attributes:
        center: p_WS, the shoulder frame's origin in the world at the default configuration
            (3,) [m].
        radius: max over q of |p_WT(q) - p_WS(q)| [m].
        q: the configuration (plant positions) that attains it.
    """

    center: np.ndarray
    radius: float
    q: np.ndarray


def measure_reach(plant: MultibodyPlant, shoulder: Frame, tool: Frame, *,
                  seed: int = 0) -> Reach:
    """The largest distance from ``shoulder``'s origin to ``tool``'s origin over every
    configuration of ``plant`` within its position limits.

    A bounded local search (truncated Newton, TNC, on -|p_ST|^2 with the exact gradient
    2 p_ST^T (J_T - J_S), translational Jacobians with respect to q) from the default
    configuration and REACH_STARTS - 1 seeded random ones; the best is returned. Joints of
    free bodies (the objects) stay at their defaults, so only the robot's joints move. The
    shoulder should be a point that no joint moves (on the WAM, ``wam_link1``'s origin, where
    the first two axes meet): ``center`` is its default world position.

    Args:
        plant: a finalized plant.
        shoulder, tool: frames of ``plant``.
        seed: of the random starts.
    """
    from scipy.optimize import minimize  # noqa: PLC0415 (scipy is slow to import)

    context = plant.CreateDefaultContext()
    q0 = plant.GetPositions(context).copy()
    lower = plant.GetPositionLowerLimits().copy()
    upper = plant.GetPositionUpperLimits().copy()
    for body_index in plant.GetFloatingBaseBodies():
        body = plant.get_body(body_index)
        start = body.floating_positions_start()
        lower[start:start + 7] = upper[start:start + 7] = q0[start:start + 7]
    world = plant.world_frame()

    def negative_square(q: np.ndarray) -> tuple[float, np.ndarray]:
        plant.SetPositions(context, q)
        p_ST = (tool.CalcPoseInWorld(context).translation()
                - shoulder.CalcPoseInWorld(context).translation())
        J = [plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kQDot, frame, np.zeros(3), world, world)
            for frame in (tool, shoulder)]
        return -float(p_ST @ p_ST), -2.0 * p_ST @ (J[0] - J[1])

    finite_lower = np.where(np.isfinite(lower), lower, -np.pi)
    finite_upper = np.where(np.isfinite(upper), upper, np.pi)
    rng = np.random.default_rng(seed)
    starts = [np.clip(q0, finite_lower, finite_upper)] + [
        rng.uniform(finite_lower, finite_upper) for _ in range(REACH_STARTS - 1)]
    bounds = [(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
              for lo, hi in zip(lower, upper, strict=True)]
    best = min((minimize(negative_square, q, jac=True, method="TNC", bounds=bounds)
                for q in starts), key=lambda result: result.fun)
    plant.SetPositions(context, q0)
    center = shoulder.CalcPoseInWorld(context).translation().copy()
    return Reach(center=center, radius=float(np.sqrt(-best.fun)), q=best.x.copy())


__all__ = ["REACH_STARTS", "Reach", "measure_reach"]
