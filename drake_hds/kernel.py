"""Equations written once: compiled with numba for ``float``, run as written for AutoDiffXd and
Expression.

A *kernel* is a plain Python function in numba's subset: loops over small arrays, scalar
arithmetic, and the scalar helpers of this module for everything that branches on a value or
calls a transcendental function (``maximum``, ``where``, ``sqrt``, ...). :func:`kernel` compiles
it with ``numba.njit(cache=True)``: the first call on a fresh machine compiles it and writes the
machine code next to the source (``__pycache__/*.nbi``, ``*.nbc``); every later process loads
it. The same function runs uncompiled for the other scalar types of Drake, so a LeafSystem
that calls its kernels converts to ``AutoDiffXd`` (``Linearize``) and ``Expression``
(symbolic analysis) with the very equations it simulates with::

    @kernel
    def leak(x, tau, out):
        for i in range(x.shape[0]):
            out[i] = -x[i] / tau + km.tanh(x[i])

    leak(x, 0.1, out)                      # float arrays: the compiled code
    leak.generic(x_ad, 0.1, out_ad)        # object arrays of AutoDiffXd or Expression

``kernel.generic`` is the same code object with this module's helpers (and every other kernel
it calls) replaced by their generic versions: :data:`generic` maps them to ``pydrake.math``
(which overloads ``max``, ``sqrt``, ... for all three scalar types) and to
``pydrake.symbolic.if_then_else`` for an Expression condition. :func:`for_scalar` picks the
version for a system's scalar type.

Rules for a kernel's body, so that both versions mean the same:

- no ``if`` on a value of the scalar type (an Expression comparison is a Formula): use
  :func:`where`, :func:`maximum`, :func:`minimum`, :func:`clip`. ``if`` on integers and on
  constant parameters (flags, sizes) is fine. :func:`where` evaluates both branches, so each
  must be safe on its own (no division that the branch not taken would guard);
- write results into arrays the caller passes (the caller allocates ``float`` arrays for the
  compiled version and ``object`` arrays for the generic one); allocate no temporaries of
  the scalar type inside a kernel;
- float division by zero gives inf or nan, as in numpy (``error_model="numpy"``), not an
  exception.

numba's cache is keyed on the kernel's own source file: after editing a helper of this module,
delete the ``__pycache__/*.nbi`` files of the kernels that call it (the project's tests do
not depend on a warm cache).
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np
from pydrake import math as _pm
from pydrake import symbolic as _sym

_JIT = dict(cache=True, error_model="numpy")

#: The float helpers of this module, by name, and what stands for each in generic code.
_HELPERS: dict[str, object] = {}


def _helper(fn):
    compiled = numba.njit(**_JIT)(fn)
    _HELPERS[fn.__name__] = compiled
    return compiled


@_helper
def sqrt(x):
    """Square root."""
    return math.sqrt(x)


@_helper
def exp(x):
    """Exponential."""
    return math.exp(x)


@_helper
def tanh(x):
    """Hyperbolic tangent."""
    return math.tanh(x)


@_helper
def atan2(y, x):
    """atan2(y, x)."""
    return math.atan2(y, x)


@_helper
def fabs(x):
    """|x|."""
    return abs(x)


@_helper
def maximum(a, b):
    """max(a, b) as ``std::max``: ``b if a < b else a``."""
    return b if a < b else a


@_helper
def minimum(a, b):
    """min(a, b) as ``std::min``: ``b if b < a else a``."""
    return b if b < a else a


@_helper
def clip(x, lo, hi):
    """min(hi, max(lo, x)); NaN gives lo, as std::min(hi, std::max(lo, x))."""
    x = x if lo < x else lo
    return x if x < hi else hi


@_helper
def isfinite(x):
    """Whether x is finite (generic: always True; a symbolic value has no number to check)."""
    return math.isfinite(x)


@_helper
def where(condition, then_value, else_value):
    """``then_value if condition else else_value`` (both already evaluated)."""
    return then_value if condition else else_value


def _expression(value):
    return value if isinstance(value, _sym.Expression) else _sym.Expression(value)


def _generic_where(condition, then_value, else_value):
    if isinstance(condition, _sym.Formula):
        return _sym.if_then_else(condition, _expression(then_value), _expression(else_value))
    return then_value if condition else else_value


def _generic_clip(x, lo, hi):
    return _pm.min(hi, _pm.max(lo, x))


#: The generic stand-ins of the helpers, for AutoDiffXd and Expression (and float).
generic = types.SimpleNamespace(
    sqrt=_pm.sqrt, exp=_pm.exp, tanh=_pm.tanh, atan2=_pm.atan2, fabs=_pm.abs,
    maximum=_pm.max, minimum=_pm.min, clip=_generic_clip, where=_generic_where,
    isfinite=lambda x: True,
)

_THIS_MODULE = None  # this module, set below (a kernel's global ``km`` names it)


class _Generic:
    """The generic version of one kernel: its code with generic globals, built on first use
    (when every kernel it may call has been defined)."""

    def __init__(self, fn):
        self._fn = fn
        self._clone = None
        self.__name__ = fn.__name__
        self.__doc__ = fn.__doc__

    def __call__(self, *args):
        if self._clone is None:
            self._clone = _generic_clone(self._fn)
        return self._clone(*args)


def _generic_value(value):
    if value is _THIS_MODULE:
        return generic
    for name, helper in _HELPERS.items():
        if value is helper:
            return getattr(generic, name)
    inner = getattr(value, "generic", None)
    if isinstance(inner, _Generic):
        return inner
    return value


def _generic_clone(fn):
    namespace = {name: _generic_value(value) for name, value in fn.__globals__.items()}
    return types.FunctionType(fn.__code__, namespace, fn.__name__, fn.__defaults__,
                              fn.__closure__)


def kernel(fn):
    """Compiles ``fn`` for float (``numba.njit(cache=True)``); ``.generic`` runs it as written
    on any scalar type. See the module docstring for the rules of its body."""
    compiled = numba.njit(**_JIT)(fn)
    compiled.generic = _Generic(fn)
    return compiled


def compiled(fn):
    """Compiles a float-only kernel (``numba.njit(cache=True)``): code that branches on its
    values freely, for systems that never convert to another scalar type (the task
    kinematics, the controller)."""
    return numba.njit(**_JIT)(fn)


def for_scalar(compiled_kernel, T):
    """The kernel for a system of scalar type ``T``: compiled for float, else generic."""
    return compiled_kernel if T is float else compiled_kernel.generic


def scalar_array(T, shape) -> np.ndarray:
    """A scratch array for a kernel of scalar type ``T``: float zeros, or an object array."""
    if T is float:
        return np.zeros(shape)
    out = np.empty(shape, dtype=object)
    out.fill(T(0.0))
    return out


import sys as _sys  # noqa: E402  (the module object, for the generic globals)

_THIS_MODULE = _sys.modules[__name__]

__all__ = [
    "atan2",
    "clip",
    "compiled",
    "exp",
    "fabs",
    "for_scalar",
    "generic",
    "isfinite",
    "kernel",
    "maximum",
    "minimum",
    "scalar_array",
    "sqrt",
    "tanh",
    "where",
]
