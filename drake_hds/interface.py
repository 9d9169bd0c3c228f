"""The interface that movement primitives and activation dynamics share (paper Sections II-III).

Every MP and every activation dynamics (AD) takes an activation a in [0, 1] from each of its
parents and reports three signals to them, in this order (:data:`SIGNALS`): goal distance g,
responsibility r and prediction error p, each in [0, 1]. A child of several parents is
activated by the probabilistic OR of their activations (:func:`activation_or`).

A parent AD gives all its children their activations on one output port (one element per
child), and each child reads its own element of it: :class:`ActivationInput` says which port
and which element. So no Demultiplexer sits between a parent and its children, and a parent's
activations cost one output evaluation per step whatever the number of children.

:func:`exponential_step_factor` is the step of the exponential integrator with which the MPs
and ADs advance their states at a fixed step (see :func:`exponential_step_factor`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drake_hds import kernel as km
from drake_hds.kernel import kernel

#: The signals a child reports to its parents, in port order.
SIGNALS = ("goal_distance", "responsibility", "prediction_error")


@dataclass(frozen=True)
class ActivationInput:
    """One parent's activation as a system reads it: element ``index`` of the input port
    ``name`` of size ``size`` (the parent's ``child_activation`` output).

    The default, ``ActivationInput()``, is the plain interface: one input ``activation`` of
    size 1.
    """

    name: str = "activation"
    size: int = 1
    index: int = 0

    def validate(self, where: str) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"{where}.name: expected a port name, got {self.name!r}")
        if not isinstance(self.size, int) or self.size < 1:
            raise ValueError(f"{where}.size: expected an integer >= 1, got {self.size!r}")
        if not isinstance(self.index, int) or not 0 <= self.index < self.size:
            raise ValueError(
                f"{where}.index: expected an integer in [0, {self.size}), got {self.index!r}")


class ActivationInputs:
    """A system's activation input ports, one per parent (:class:`ActivationInput`), declared
    on ``system``; calling it gives the activation in a context: the probabilistic OR of the
    parents' elements (:func:`activation_or`), the one parent's clipped to [0, 1] at once for
    a float system."""

    def __init__(self, system, parents, *, is_float: bool):
        self._parents = tuple(parents)
        self.ports = [system.DeclareVectorInputPort(p.name, p.size) for p in self._parents]
        self._single = ((self.ports[0], self._parents[0].index)
                        if is_float and len(self._parents) == 1 else None)

    def __call__(self, context):
        if self._single is not None:
            port, index = self._single
            return min(1.0, max(0.0, port.Eval(context)[index]))
        return activation_or([port.Eval(context)[parent.index] for port, parent
                              in zip(self.ports, self._parents, strict=True)])


def state_vector(context, index: int | None, *, is_float: bool):
    """A system's state in its ``context``: the continuous state (index None, a copy) or the
    discrete group ``index`` (for a float system Drake's vector in place; object arrays must
    be copied)."""
    if index is None:
        return context.get_continuous_state_vector().CopyToVector()
    vector = context.get_discrete_state(index)
    return vector.get_value() if is_float else vector.CopyToVector()


def check_activation_inputs(where: str, inputs) -> tuple[ActivationInput, ...]:
    """The activation inputs as a tuple, each checked, with distinct port names.

    Raises:
        ValueError: naming the input that is not as expected.
    """
    inputs = tuple(inputs)
    if not inputs:
        raise ValueError(f"{where}: expected at least one activation input")
    for k, item in enumerate(inputs):
        if not isinstance(item, ActivationInput):
            raise ValueError(f"{where}[{k}]: expected an ActivationInput, got {item!r}")
        item.validate(f"{where}[{k}]")
    names = [item.name for item in inputs]
    if len(set(names)) != len(names):
        raise ValueError(f"{where}: expected distinct port names, got {names}")
    return inputs


def _clip_float(x: float, lo: float, hi: float) -> float:
    # max(lo, nan) is lo, as std::max(lo, nan): NaN gives lo, like kernel.clip.
    return min(hi, max(lo, x))


def activation_or(values):
    """a = 1 - prod_k (1 - clip(a_k, 0, 1)): the probabilistic OR of the parents' activations
    (a sequence of scalars of any type); clip(a_1, 0, 1) for one parent. Equal to a_k when
    every other parent gives 0, monotone in each a_k, and 1 when one parent gives 1."""
    if len(values) == 0:
        raise ValueError("activation_or: expected at least one activation")
    clip = _clip_float if all(isinstance(v, float) for v in values) else km.generic.clip
    first = clip(values[0], 0.0, 1.0)
    if len(values) == 1:
        return first
    rest = 1.0 - first
    for value in values[1:]:
        rest = rest * (1.0 - clip(value, 0.0, 1.0))
    return 1.0 - rest


@kernel
def exponential_step_factor(rate, h):
    """phi = (1 - exp(-rate h)) / rate, the factor of an exponential-Euler step.

    A state z with dz/dt = f and a linear decay of ``rate`` lambda in f (f = b - lambda z)
    advances by z + phi f: exact for constant b, equal to the explicit Euler step h f as
    lambda h -> 0, and stable for every h (z never overshoots the value it decays to).
    ``rate`` >= 0; for rate h below 1e-6 the series h (1 - x/2 + x^2/6) is used.
    """
    x = rate * h
    series = h * (1.0 - 0.5 * x + x * x / 6.0)
    exact = (1.0 - km.exp(-x)) / km.maximum(rate, 1e-300)
    return km.where(x < 1e-6, series, exact)


def exponential_step_factor_float(rate: float, h: float) -> float:
    """:func:`exponential_step_factor` for Python floats (no kernel call)."""
    x = rate * h
    if x < 1e-6:
        return h * (1.0 - 0.5 * x + x * x / 6.0)
    return -math.expm1(-x) / rate


__all__ = [
    "ActivationInputs",
    "state_vector",
    "ActivationInput",
    "SIGNALS",
    "activation_or",
    "check_activation_inputs",
    "exponential_step_factor",
    "exponential_step_factor_float",
]
