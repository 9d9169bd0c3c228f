"""External disturbances of a scenario: pushes on bodies, applied through the plant's
``applied_spatial_force`` input (physics, never a change of pose by hand)."""


import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import LeafSystem


@dataclass
class Push:
    """A constant force on a body for a time window.

    Attributes:
        body: the body's name (e.g. ``"book"``); ``model`` disambiguates if needed.
        model: the model instance name, or "" to search all instances.
        start: when the push starts [s].
        duration: how long it lasts [s].
        force: f_W [N], in the world frame.
        torque: tau_W [N m], in the world frame.
        point: p_BoBq_B [m], where on the body the force acts, in the body frame.
    """

    body: str = "book"
    model: str = ""
    start: float = 1.0
    duration: float = 0.1
    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    point: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def validate(self, where: str = "Push") -> None:
        for key in ("start", "duration"):
            value = getattr(self, key)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"{where}.{key}: expected a finite time >= 0 s, got {value!r}")
        for key in ("force", "torque", "point"):
            value = getattr(self, key)
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"{where}.{key}: expected 3 finite numbers, got {value!r}")


class PushDisturbances(LeafSystem):
    """Outputs the pushes that are active at the current time as externally applied forces.

    .. pydrake_system::

        name: PushDisturbances
        output_ports:
        - applied_spatial_force

    Connect ``applied_spatial_force`` to the plant's input of the same name. The output
    depends on time only; the pushes switch at their start and end times, which the
    simulator resolves to its step (one plant step, 1 ms, for a discrete plant).
    """

    def __init__(self, plant: MultibodyPlant, pushes: Sequence[Push]):
        super().__init__()
        self._forces = []
        for k, push in enumerate(pushes):
            push.validate(f"disturbances[{k}]")
            if push.model:
                if not plant.HasModelInstanceNamed(push.model):
                    raise ValueError(
                        f"disturbances[{k}].model: no model instance named {push.model!r}"
                    )
                model = plant.GetModelInstanceByName(push.model)
                if not plant.HasBodyNamed(push.body, model):
                    raise ValueError(
                        f"disturbances[{k}].body: no body {push.body!r} in {push.model!r}"
                    )
                body = plant.GetBodyByName(push.body, model)
            else:
                if not plant.HasBodyNamed(push.body):
                    raise ValueError(f"disturbances[{k}].body: no body named {push.body!r}")
                body = plant.GetBodyByName(push.body)
            force = ExternallyAppliedSpatialForce()
            force.body_index = body.index()
            force.p_BoBq_B = np.asarray(push.point, dtype=float)
            force.F_Bq_W = SpatialForce(
                tau=np.asarray(push.torque, dtype=float), f=np.asarray(push.force, dtype=float)
            )
            self._forces.append((push.start, push.start + push.duration, force))
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            prerequisites_of_calc={self.time_ticket()},
        )

    def _calc(self, context, output) -> None:
        t = context.get_time()
        output.set_value([f for start, end, f in self._forces if start <= t < end])
