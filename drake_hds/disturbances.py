"""External disturbances of a scenario, all physical (never a change of pose by hand):

- :class:`Push`: a force on a body, applied through the plant's ``applied_spatial_force``
  input by :class:`PushDisturbances`;
- :class:`FrictionChange`: the friction coefficient of a body's collision geometries changed
  for a time window (a slippery cover), applied to the SceneGraph context by
  :class:`FrictionChanges` between simulator steps (:func:`advance_with_changes`).
"""


import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import ProximityProperties, RoleAssign, SceneGraph
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import CoulombFriction, ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.analysis import Simulator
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
        _validate_window(self, where)
        for key in ("force", "torque", "point"):
            value = getattr(self, key)
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"{where}.{key}: expected 3 finite numbers, got {value!r}")


def _validate_window(obj, where: str) -> None:
    for key in ("start", "duration"):
        value = getattr(obj, key)
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise ValueError(f"{where}.{key}: expected a finite time >= 0 s, got {value!r}")


@dataclass
class FrictionChange:
    """The Coulomb friction of a body's collision geometries changed for a time window: a
    physical parameter of the scene, e.g. a slippery book cover. In a scenario file it is a
    tagged item of ``disturbances``: ``- !FrictionChange {body: book, start: 3.4, ...}``.

    During [start, start + duration) the body's geometries have static and dynamic friction
    ``mu``; before and after, their own (the model's). The contact between two geometries
    combines their coefficients as Drake does, 2 mu_A mu_B / (mu_A + mu_B).

    Attributes:
        body: the body's name; ``model`` disambiguates if needed. "" with a ``model``: every
            body of that model instance (e.g. ``{model: hand, body: ""}``, slippery finger
            pads).
        model: the model instance name, or "" to search all instances.
        start: when the change starts [s].
        duration: how long it lasts [s].
        mu: the friction coefficient during the window (> 0).
    """

    body: str = "book"
    model: str = ""
    start: float = 1.0
    duration: float = 0.1
    mu: float = 0.1

    def validate(self, where: str = "FrictionChange") -> None:
        _validate_window(self, where)
        if not isinstance(self.mu, (int, float)) or not math.isfinite(self.mu) or self.mu <= 0:
            raise ValueError(f"{where}.mu: expected a finite friction coefficient > 0, "
                             f"got {self.mu!r}")


def _find_body(plant: MultibodyPlant, body: str, model: str, where: str):
    if model:
        if not plant.HasModelInstanceNamed(model):
            raise ValueError(f"{where}.model: no model instance named {model!r}")
        instance = plant.GetModelInstanceByName(model)
        if not plant.HasBodyNamed(body, instance):
            raise ValueError(f"{where}.body: no body {body!r} in {model!r}")
        return plant.GetBodyByName(body, instance)
    if not plant.HasBodyNamed(body):
        raise ValueError(f"{where}.body: no body named {body!r}")
    return plant.GetBodyByName(body)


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

    def __init__(self, plant: MultibodyPlant, pushes: Sequence[Push], *,
                 where: Sequence[str] | None = None):
        """Args: the finalized plant; the pushes; ``where``, each push's name in error
        messages (default ``disturbances[k]``)."""
        super().__init__()
        self._forces = []
        for k, push in enumerate(pushes):
            name = where[k] if where is not None else f"disturbances[{k}]"
            push.validate(name)
            body = _find_body(plant, push.body, push.model, name)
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


class FrictionChanges:
    """Applies :class:`FrictionChange` windows to a diagram's SceneGraph context.

    A change of a geometry's proximity properties is a change of the SceneGraph context (its
    geometry state), not of a port, so no LeafSystem can make it during a step. The windows
    are applied between simulator steps instead: :func:`advance_with_changes` stops the
    simulation at every window boundary and calls :meth:`Apply`, which gives each geometry
    the friction of the window active at the context's time (``start <= t < end``, as for
    :class:`PushDisturbances`), or its own outside every window. The plant reads the
    friction from the SceneGraph context at its next step.
    """

    def __init__(self, plant: MultibodyPlant, scene_graph: SceneGraph,
                 changes: Sequence[FrictionChange], *, where: Sequence[str] | None = None):
        """Args: the finalized plant and its SceneGraph; the changes; ``where``, each change's
        name in error messages (default ``disturbances[k]``)."""
        self._plant = plant
        self._scene_graph = scene_graph
        inspector = scene_graph.model_inspector()
        self._windows = []
        geometry_ids = set()
        for k, change in enumerate(changes):
            name = where[k] if where is not None else f"disturbances[{k}]"
            change.validate(name)
            if change.body:
                bodies = [_find_body(plant, change.body, change.model, name)]
            elif not change.model:
                raise ValueError(f"{name}.body: expected a body name (or a model with body "
                                 f"\"\" for all its bodies), got \"\"")
            elif not plant.HasModelInstanceNamed(change.model):
                raise ValueError(f"{name}.model: no model instance named {change.model!r}")
            else:
                instance = plant.GetModelInstanceByName(change.model)
                bodies = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
            ids = [g for body in bodies for g in plant.GetCollisionGeometriesForBody(body)]
            if not ids:
                raise ValueError(f"{name}: {change.body or change.model!r} has no collision "
                                 "geometry")
            self._windows.append((change.start, change.start + change.duration,
                                  float(change.mu), tuple(ids)))
            geometry_ids.update(ids)
        self._original = {
            g: ProximityProperties(inspector.GetProximityProperties(g)) for g in geometry_ids
        }

    def IsActive(self, t: float) -> bool:
        """Whether a window holds at time ``t`` (``start <= t < end``)."""
        return any(start <= t < end for start, end, _, _ in self._windows)

    def boundaries(self) -> list[float]:
        """The start and end times of every window, sorted, without repeats."""
        return sorted({t for start, end, _, _ in self._windows for t in (start, end)})

    def Apply(self, root_context) -> None:
        """Sets every changed geometry's friction to the value for the context's time."""
        t = root_context.get_time()
        friction = {}
        for start, end, mu, ids in self._windows:
            if start <= t < end:
                friction.update(dict.fromkeys(ids, mu))
        context = self._scene_graph.GetMyMutableContextFromRoot(root_context)
        source_id = self._plant.get_source_id()
        for geometry_id, original in self._original.items():
            properties = ProximityProperties(original)
            if geometry_id in friction:
                mu = friction[geometry_id]
                properties.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
            self._scene_graph.AssignRole(context, source_id, geometry_id, properties,
                                         RoleAssign.kReplace)


def advance_with_changes(simulator: Simulator, t_final: float,
                         changes: FrictionChanges | None) -> None:
    """``simulator.AdvanceTo(t_final)``, stopping at each window boundary of ``changes`` on
    the way to apply them (the simulator must be initialized). A window that began before
    the context's time (a simulator started within it) is applied first."""
    if changes is not None:
        context = simulator.get_mutable_context()
        t0 = context.get_time()
        if changes.IsActive(t0) and t0 not in changes.boundaries():
            changes.Apply(context)
        for t in changes.boundaries():
            if context.get_time() <= t < t_final:
                simulator.AdvanceTo(t)
                changes.Apply(context)
    simulator.AdvanceTo(t_final)
