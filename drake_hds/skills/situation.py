"""The situation that responsibility models read: poses of named bodies, from the plant state."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import InputPort, LeafSystem, OutputPort

from drake_hds.instrument import callback


def _pose_in_q(body: RigidBody) -> bool:
    """Whether the body's world pose is its floating joint's quaternion and translation."""
    return body.is_floating_base_body() and body.has_quaternion_dofs()


class BodySituation(LeafSystem):
    """The situation vectors that responsibility models read, stacked: poses of named bodies.

    .. pydrake_system::

        name: BodySituation
        input_ports:
        - plant_state
        output_ports:
        - situation

    It reads the simulator's ground truth (the plant state), and so stands in for perception
    (an object tracker, for instance). ``plant_state`` is the plant's [q; v]. ``situation``
    stacks, for each requested (body, signal), 3 numbers: ``position`` is the body frame's
    origin in the world (m), ``up_axis`` its z axis in the world ((0, 0, 1) for a book standing
    upright, horizontal when it lies flat); :meth:`start` says where each one starts. A
    floating body's signals come from its quaternion and translation in q directly; any other
    body's from the plant's kinematics on a scratch context. One evaluation per plant state.
    """

    SIZE = 3

    def __init__(self, plant, signals: Sequence[tuple[RigidBody, str]]):
        super().__init__()
        self.set_name("situation")
        self._plant = plant
        self._signals: list[tuple[RigidBody, str]] = []
        self._starts: dict[tuple[int, str], int] = {}
        for body, signal in signals:
            if signal not in ("position", "up_axis"):
                raise ValueError(f"BodySituation: signal: expected 'position' or 'up_axis', "
                                 f"got {signal!r}")
            key = (int(body.index()), signal)
            if key not in self._starts:
                self._starts[key] = self.SIZE * len(self._signals)
                self._signals.append((body, signal))
        self._scratch = (
            plant.CreateDefaultContext()
            if any(not _pose_in_q(body) for body, _ in self._signals) else None
        )
        nx = plant.num_positions() + plant.num_velocities()
        self._plant_state = self.DeclareVectorInputPort(name="plant_state", size=nx)
        self._situation = self.DeclareVectorOutputPort(
            "situation", self.SIZE * len(self._signals), callback(self, "situation", self._calc),
            prerequisites_of_calc={self._plant_state.ticket()},
        )

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_situation_output_port(self) -> OutputPort:
        return self._situation

    def start(self, body: RigidBody, signal: str) -> int:
        """Where ``signal`` ("position" or "up_axis") of ``body`` starts in ``situation``."""
        return self._starts[(int(body.index()), signal)]

    def _calc(self, context, output) -> None:
        x = self._plant_state.Eval(context)
        out = output.get_mutable_value()
        for k, (body, signal) in enumerate(self._signals):
            block = out[self.SIZE * k : self.SIZE * (k + 1)]
            if _pose_in_q(body):
                i = body.floating_positions_start()
                if signal == "position":
                    block[:] = x[i + 4 : i + 7]
                    continue
                w, qx, qy, qz = x[i : i + 4]
                n2 = w * w + qx * qx + qy * qy + qz * qz
                # Third column of the rotation matrix of the (possibly unnormalised)
                # quaternion.
                block[:] = np.array([2 * (qx * qz + w * qy), 2 * (qy * qz - w * qx),
                                     w * w - qx * qx - qy * qy + qz * qz]) / n2
                continue
            self._plant.SetPositionsAndVelocities(self._scratch, x)
            X_WB = self._plant.EvalBodyPoseInWorld(self._scratch, body)
            block[:] = (X_WB.translation() if signal == "position"
                        else X_WB.rotation().matrix()[:, 2])


__all__ = ["BodySituation"]
