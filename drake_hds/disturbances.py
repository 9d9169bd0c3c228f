"""External disturbances of a scenario, all physical (never a change of pose by hand):

- :class:`Push`: a force on a body, applied through the plant's ``applied_spatial_force``
  input by :class:`PushDisturbances`;
- :class:`FrictionChange`: the friction coefficient of a body's collision geometries changed
  for a time window (a slippery cover), applied to the SceneGraph context by
  :class:`FrictionChanges` between simulator steps (:func:`advance_with_changes`).

A window starts at a fixed time, or ``start`` seconds after an event of the run: with
``after: NAME``, after the activation of the primitive or skill NAME first rose through
:data:`TRIGGER_LEVEL` (:class:`DisturbanceTrigger` records when). A slip triggered by
``after: Lift`` meets every coordinator in the same phase of its lift, whenever each lifts.
"""


import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import ProximityProperties, RoleAssign, SceneGraph
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import CoulombFriction, ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_hds.outputs.metrics import ON_LEVEL

#: An activation at or above this level fires the triggers named after its primitive or skill:
#: the on level of the run's events.
TRIGGER_LEVEL = ON_LEVEL


@dataclass
class Push:
    """A constant force on a body for a time window.

    Attributes:
        body: the body's name; ``model`` disambiguates if needed; null (the default): the
            target object of the scenario's skill spec (:func:`on_body`).
        model: the model instance name, or "" to search all instances.
        start: when the push starts [s].
        duration: how long it lasts [s].
        force: f_W [N], in the world frame.
        torque: tau_W [N m], in the world frame.
        point: p_BoBq_B [m], where on the body the force acts, in the body frame.
        after: "" (``start`` is a time of the run) or the name of a primitive or skill:
            ``start`` then counts from the first time its activation rose through
            :data:`TRIGGER_LEVEL`, and the push never happens if it does not.
    """

    body: str | None = None
    model: str = ""
    start: float = 1.0
    duration: float = 0.1
    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    point: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    after: str = ""

    def validate(self, where: str = "Push") -> None:
        _validate_window(self, where)
        for key in ("force", "torque", "point"):
            value = getattr(self, key)
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"{where}.{key}: expected 3 finite numbers, got {value!r}")
        if not any(self.force) and not any(self.torque):
            raise ValueError(f"{where}.force: expected a force or a torque that is not zero, "
                             f"got force {self.force!r} and torque {self.torque!r}")


def _validate_window(obj, where: str) -> None:
    for key in ("start", "duration"):
        value = getattr(obj, key)
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise ValueError(f"{where}.{key}: expected a finite time >= 0 s, got {value!r}")
    if not isinstance(obj.after, str):
        raise ValueError(f"{where}.after: expected \"\" or the name of a primitive or skill, "
                         f"got {obj.after!r}")


@dataclass
class FrictionChange:
    """The Coulomb friction of a body's collision geometries changed for a time window: a
    physical parameter of the scene, e.g. a slippery cover of the object. In a scenario file it
    is a tagged item of ``disturbances``: ``- !FrictionChange {start: 3.4, mu: 0.05, ...}``.

    During [start, start + duration) the body's geometries have static and dynamic friction
    ``mu``; before and after, their own (the model's). The contact between two geometries
    combines their coefficients as Drake does, 2 mu_A mu_B / (mu_A + mu_B).

    Attributes:
        body: the body's name; ``model`` disambiguates if needed. "" with a ``model``: every
            body of that model instance (e.g. ``{model: hand, body: ""}``, slippery finger
            pads). Null (the default) without a ``model``: the target object, as for
            :class:`Push`.
        model: the model instance name, or "" to search all instances.
        start: when the change starts [s].
        duration: how long it lasts [s].
        mu: the friction coefficient during the window (> 0).
        after: "" or the primitive or skill whose first activation ``start`` counts from, as
            for :class:`Push`.
    """

    body: str | None = None
    model: str = ""
    start: float = 1.0
    duration: float = 0.1
    mu: float = 0.1
    after: str = ""

    def validate(self, where: str = "FrictionChange") -> None:
        _validate_window(self, where)
        if not isinstance(self.mu, (int, float)) or not math.isfinite(self.mu) or self.mu <= 0:
            raise ValueError(f"{where}.mu: expected a finite friction coefficient > 0, "
                             f"got {self.mu!r}")


def on_body(disturbance: Push | FrictionChange, target: RigidBody) -> Push | FrictionChange:
    """The disturbance with ``target`` (a free body, e.g. the skill's target object) as its
    body if it names none (``body`` null and no ``model``), else as it is."""
    if disturbance.body is not None or disturbance.model:
        return disturbance
    plant = target.GetParentPlant()
    return dataclasses.replace(disturbance, body=target.name(),
                               model=plant.GetModelInstanceName(target.model_instance()))


def _find_body(plant: MultibodyPlant, body: str | None, model: str, where: str):
    if body is None:
        raise ValueError(f"{where}.body: expected a body name (null means the skill's target "
                         f"object, which only a scenario knows)")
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


def trigger_names(disturbances: Sequence[Push | FrictionChange]) -> list[str]:
    """The primitives and skills that ``disturbances`` start after, sorted, without repeats."""
    return sorted({d.after for d in disturbances if d.after})


class DisturbanceTrigger(LeafSystem):
    """Records when each named activation first rose through :data:`TRIGGER_LEVEL`.

    .. pydrake_system::

        name: DisturbanceTrigger
        input_ports:
        - <name> (one per name)
        output_ports:
        - trigger_times

    The discrete state holds one time per name, +inf until its activation (a scalar input
    port named after it) is at or above the level at a periodic update; then the update's
    time, for good. ``trigger_times`` is that state (it depends on nothing else). With the
    plant's step as the period, a trigger is resolved to the plant step, as the run's events
    are.
    """

    def __init__(self, names: Sequence[str], period: float):
        """Args: the primitives' and skills' names; the update period [s] (> 0)."""
        super().__init__()
        if not names or len(set(names)) != len(names):
            raise ValueError(f"DisturbanceTrigger: expected distinct names, got {list(names)!r}")
        if not period > 0:
            raise ValueError(f"DisturbanceTrigger: expected a period > 0 s, got {period!r}")
        self._names = list(names)
        self._inputs = [self.DeclareVectorInputPort(name, 1) for name in self._names]
        self._state = self.DeclareDiscreteState(np.full(len(self._names), np.inf))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("trigger_times", self._state)

    def names(self) -> list[str]:
        return list(self._names)

    def _update(self, context, discrete_state) -> EventStatus:
        times = context.get_discrete_state(self._state).get_value().copy()
        t = context.get_time()
        for k, port in enumerate(self._inputs):
            if math.isinf(times[k]) and port.Eval(context)[0] >= TRIGGER_LEVEL:
                times[k] = t
        discrete_state.set_value(self._state, times)
        return EventStatus.Succeeded()

    def Times(self, context) -> np.ndarray:
        """The trigger times in the names' order [s], +inf for those not yet fired;
        ``context`` is this system's."""
        return context.get_discrete_state(self._state).get_value()

    def TriggerTimes(self, context) -> dict[str, float | None]:
        """Name -> when its activation first reached the level [s], or None (not yet);
        ``context`` is this system's."""
        return {name: None if math.isinf(t) else float(t)
                for name, t in zip(self._names, self.Times(context), strict=True)}


def resolve_disturbances(disturbances: Sequence[Push | FrictionChange],
                         trigger_times: dict[str, float | None]) -> list[Push | FrictionChange]:
    """The disturbances with absolute start times (``after`` cleared): a triggered one starts
    ``start`` after its trigger's time; one whose trigger never fired is left out."""
    resolved = []
    for d in disturbances:
        if not d.after:
            resolved.append(d)
        elif trigger_times.get(d.after) is not None:
            resolved.append(dataclasses.replace(
                d, start=trigger_times[d.after] + d.start, after=""))
    return resolved


def _trigger_indices(disturbances, triggers: Sequence[str], where: Sequence[str]) -> list:
    """Each disturbance's trigger index in ``triggers`` (None for an absolute start)."""
    indices = []
    for d, name in zip(disturbances, where, strict=True):
        if d.after and d.after not in triggers:
            raise ValueError(f"{name}.after: {d.after!r} is not among the triggers "
                             f"{list(triggers)!r}")
        indices.append(triggers.index(d.after) if d.after else None)
    return indices


class PushDisturbances(LeafSystem):
    """Outputs the pushes that are active at the current time as externally applied forces.

    .. pydrake_system::

        name: PushDisturbances
        input_ports:
        - trigger_times (only with pushes that start after an event)
        output_ports:
        - applied_spatial_force

    Connect ``applied_spatial_force`` to the plant's input of the same name, and
    ``trigger_times`` to a :class:`DisturbanceTrigger`'s output of that name. Without
    triggered pushes the output depends on time only; the pushes switch at their start and
    end times, which the simulator resolves to its step (one plant step, 1 ms, for a discrete
    plant).
    """

    def __init__(self, plant: MultibodyPlant, pushes: Sequence[Push], *,
                 where: Sequence[str] | None = None, triggers: Sequence[str] = ()):
        """Args: the finalized plant; the pushes; ``where``, each push's name in error
        messages (default ``disturbances[k]``); ``triggers``, the names of the
        :class:`DisturbanceTrigger` whose ``trigger_times`` the triggered pushes read."""
        super().__init__()
        where = list(where) if where is not None else [
            f"disturbances[{k}]" for k in range(len(pushes))]
        self._forces = []
        for name, push in zip(where, pushes, strict=True):
            push.validate(name)
            body = _find_body(plant, push.body, push.model, name)
            force = ExternallyAppliedSpatialForce()
            force.body_index = body.index()
            force.p_BoBq_B = np.asarray(push.point, dtype=float)
            force.F_Bq_W = SpatialForce(
                tau=np.asarray(push.torque, dtype=float), f=np.asarray(push.force, dtype=float)
            )
            self._forces.append((push.start, push.duration, force))
        self._trigger = _trigger_indices(pushes, list(triggers), where)
        tickets = {self.time_ticket()}
        self._trigger_times = None
        if any(k is not None for k in self._trigger):
            self._trigger_times = self.DeclareVectorInputPort("trigger_times", len(triggers))
            tickets.add(self._trigger_times.ticket())
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            prerequisites_of_calc=tickets,
        )

    def _calc(self, context, output) -> None:
        t = context.get_time()
        times = (self._trigger_times.Eval(context) if self._trigger_times is not None
                 else None)
        active = []
        for (start, duration, force), k in zip(self._forces, self._trigger, strict=True):
            if k is not None:
                start += times[k]  # +inf until the trigger fires
            if start <= t < start + duration:
                active.append(force)
        output.set_value(active)


class FrictionChanges:
    """Applies :class:`FrictionChange` windows to a diagram's SceneGraph context.

    A change of a geometry's proximity properties is a change of the SceneGraph context (its
    geometry state), not of a port, so no LeafSystem can make it during a step. The windows
    are applied between simulator steps instead: :func:`advance_with_changes` stops the
    simulation at every window boundary and calls :meth:`Apply`, which gives each geometry
    the friction of the window active at the context's time (``start <= t < end``, as for
    :class:`PushDisturbances`), or its own outside every window. The plant reads the
    friction from the SceneGraph context at its next step.

    A window that starts after an event (``after``) reads its trigger's time from
    ``trigger``, a :class:`DisturbanceTrigger` of the same diagram, in the root context; it
    is not active before the trigger fires.
    """

    def __init__(self, plant: MultibodyPlant, scene_graph: SceneGraph,
                 changes: Sequence[FrictionChange], *, where: Sequence[str] | None = None,
                 trigger: DisturbanceTrigger | None = None):
        """Args: the finalized plant and its SceneGraph; the changes; ``where``, each change's
        name in error messages (default ``disturbances[k]``); ``trigger``, the system whose
        trigger times the changes with ``after`` read."""
        self._plant = plant
        self._scene_graph = scene_graph
        self._trigger = trigger
        inspector = scene_graph.model_inspector()
        where = list(where) if where is not None else [
            f"disturbances[{k}]" for k in range(len(changes))]
        self._windows = []
        geometry_ids = set()
        for name, change in zip(where, changes, strict=True):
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
            geometry_ids.update(ids)
            self._windows.append((change.start, change.start + change.duration,
                                  float(change.mu), tuple(ids)))
        # Each window's trigger index (None: a fixed start).
        self._after = _trigger_indices(changes, trigger.names() if trigger else [], where)
        self._fixed = [w for w, k in zip(self._windows, self._after, strict=True) if k is None]
        self._has_triggers = len(self._fixed) < len(self._windows)
        self._original = {
            g: ProximityProperties(inspector.GetProximityProperties(g)) for g in geometry_ids
        }

    def HasTriggers(self) -> bool:
        """Whether a window starts after an event rather than at a fixed time."""
        return self._has_triggers

    def IsActive(self, t: float) -> bool:
        """Whether a window with a fixed start holds at time ``t`` (``start <= t < end``)."""
        return any(start <= t < end for start, end, _, _ in self._fixed)

    def boundaries(self) -> list[float]:
        """The start and end times of every window with a fixed start, sorted, without
        repeats."""
        return sorted({t for start, end, _, _ in self._fixed for t in (start, end)})

    def ActiveWindows(self, root_context) -> tuple[bool, ...]:
        """Which windows hold at the context's time, triggered ones from the trigger times
        in the context."""
        t = root_context.get_time()
        offsets = [0.0] * len(self._windows)
        if self.HasTriggers():
            times = self._trigger.Times(self._trigger.GetMyContextFromRoot(root_context))
            offsets = [0.0 if k is None else times[k] for k in self._after]
        return tuple(start + dt <= t < end + dt
                     for (start, end, _, _), dt in zip(self._windows, offsets, strict=True))

    def Apply(self, root_context) -> None:
        """Sets every changed geometry's friction to the value for the context's time."""
        friction = {}
        for (_, _, mu, ids), active in zip(self._windows, self.ActiveWindows(root_context),
                                           strict=True):
            if active:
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
    the context's time (a simulator started within it) is applied first.

    Windows with fixed starts are applied at their boundaries exactly. With windows that
    start after an event, a monitor (run after the simulator's own) stops the simulation at
    the first step at which a window's activity changed, and the change is applied there:
    within one step (the plant's) of the boundary.
    """
    if changes is None:
        simulator.AdvanceTo(t_final)
        return
    context = simulator.get_mutable_context()
    if changes.HasTriggers():
        _advance_with_triggered_changes(simulator, t_final, changes)
        return
    t0 = context.get_time()
    if changes.IsActive(t0) and t0 not in changes.boundaries():
        changes.Apply(context)
    for t in changes.boundaries():
        if context.get_time() <= t < t_final:
            simulator.AdvanceTo(t)
            changes.Apply(context)
    simulator.AdvanceTo(t_final)


def _advance_with_triggered_changes(simulator: Simulator, t_final: float,
                                    changes: FrictionChanges) -> None:
    context = simulator.get_mutable_context()
    previous = simulator.get_monitor()
    changes.Apply(context)
    applied = [changes.ActiveWindows(context)]
    due = [False]

    def monitor(root_context):
        status = previous(root_context) if previous is not None else EventStatus.Succeeded()
        if status.severity() in (EventStatus.Severity.kReachedTermination,
                                 EventStatus.Severity.kFailed):
            return status
        if changes.ActiveWindows(root_context) != applied[0]:
            due[0] = True
            return EventStatus.ReachedTermination(None, "a friction change is due")
        return status

    simulator.set_monitor(monitor)
    try:
        while True:
            due[0] = False
            simulator.AdvanceTo(t_final)
            if not due[0]:
                return
            changes.Apply(context)
            applied[0] = changes.ActiveWindows(context)
    finally:
        if previous is not None:
            simulator.set_monitor(previous)
        else:
            simulator.clear_monitor()
