"""Scalar-type-generic math for the movement-primitive equations.

The MP equations are written once, on sequences of scalars, and evaluated on two scalar
types: Python floats (the LeafSystems' calc callbacks, the reference) and
``pydrake.symbolic.Expression`` (to build a C++ ``SymbolicVectorSystem``). The functions here
dispatch on the type of their arguments:

- floats (``float``, ``int``, numpy float scalars) go to :mod:`math` or plain comparisons,
  so that the float path stays as cheap as hand-written Python;
- float numpy arrays go to numpy, elementwise;
- ``Expression`` / ``Variable`` (or numpy object arrays of them) go to
  :mod:`pydrake.symbolic`.

Branches on values are written as :func:`if_then_else`, :func:`minimum` and :func:`maximum`,
whose float results are those of the Python ``if`` they replace. For floats both branches of
:func:`if_then_else` are evaluated (Python evaluates the arguments), so each branch must be
safe to evaluate on its own (no division by zero in the branch not taken); a symbolic
``if_then_else`` evaluates only the branch taken. ``min``/``max`` follow ``std::min`` and
``std::max`` (which the symbolic evaluation uses), also for NaN: ``minimum(a, b)`` is
``b if b < a else a``.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake import symbolic as _sym
from pydrake.symbolic import Expression, Formula, Variable

_FLOATS = (float, int)  # numpy float64 is a subclass of float
_SYMBOLIC = (Expression, Variable)


def is_symbolic(value) -> bool:
    """True for an Expression, Variable or Formula, or an array/sequence holding one."""
    if isinstance(value, (Expression, Variable, Formula)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype == object and any(
            isinstance(v, (Expression, Variable, Formula)) for v in value.ravel()
        )
    if isinstance(value, (list, tuple)):
        return any(is_symbolic(v) for v in value)
    return False


def as_list(values) -> list:
    """The elements of a vector as a list of scalars (floats stay Python floats)."""
    if isinstance(values, np.ndarray):
        return values.tolist()
    return list(values)


def to_expression(value) -> Expression:
    """``value`` as an Expression (a float becomes a constant)."""
    if isinstance(value, Expression):
        return value
    if isinstance(value, (Variable, *_FLOATS, np.floating)):
        return Expression(value)
    raise TypeError(f"to_expression: expected a float, Variable or Expression, got {value!r}")


def _elementwise(fn, x):
    return np.array([fn(v) for v in x.ravel()], dtype=object).reshape(x.shape)


def sqrt(x):
    """Square root."""
    if isinstance(x, _FLOATS):
        return math.sqrt(x)
    if isinstance(x, np.ndarray):
        return np.sqrt(x) if x.dtype != object else _elementwise(sqrt, x)
    return _sym.sqrt(x)


def exp(x):
    """Exponential (math.exp raises OverflowError past ~709; callers keep arguments small)."""
    if isinstance(x, _FLOATS):
        return math.exp(x)
    if isinstance(x, np.ndarray):
        return np.exp(x) if x.dtype != object else _elementwise(exp, x)
    return _sym.exp(x)


def tanh(x):
    """Hyperbolic tangent."""
    if isinstance(x, _FLOATS):
        return math.tanh(x)
    if isinstance(x, np.ndarray):
        return np.tanh(x) if x.dtype != object else _elementwise(tanh, x)
    return _sym.tanh(x)


def atan2(y, x):
    """atan2(y, x) (scalars)."""
    if isinstance(y, _FLOATS) and isinstance(x, _FLOATS):
        return math.atan2(y, x)
    return _sym.atan2(y, x)


def minimum(a, b):
    """min(a, b) as ``std::min``: ``b if b < a else a`` (scalars)."""
    if isinstance(a, _FLOATS) and isinstance(b, _FLOATS):
        return b if b < a else a
    return _sym.min(a, b)


def maximum(a, b):
    """max(a, b) as ``std::max``: ``b if a < b else a`` (scalars)."""
    if isinstance(a, _FLOATS) and isinstance(b, _FLOATS):
        return b if a < b else a
    return _sym.max(a, b)


def clip(x, lo: float, hi: float):
    """min(hi, max(lo, x)) (scalars); NaN gives lo, as std::min(hi, std::max(lo, x))."""
    if isinstance(x, _FLOATS):
        x = x if lo < x else lo
        return x if x < hi else hi
    return _sym.min(hi, _sym.max(lo, x))


def if_then_else(condition, then_value, else_value):
    """``then_value if condition else else_value``; symbolic for a Formula condition.

    For a bool condition both values have already been evaluated by the caller.
    """
    if isinstance(condition, (bool, np.bool_)):
        return then_value if condition else else_value
    return _sym.if_then_else(condition, to_expression(then_value), to_expression(else_value))


def dot(a, b):
    """sum_i a_i b_i of two sequences of scalars."""
    total = a[0] * b[0]
    for i in range(1, len(a)):
        total = total + a[i] * b[i]
    return total


def norm(v):
    """sqrt(sum_i v_i^2) of a sequence of scalars."""
    return sqrt(dot(v, v))


__all__ = [
    "as_list",
    "atan2",
    "clip",
    "dot",
    "exp",
    "if_then_else",
    "is_symbolic",
    "maximum",
    "minimum",
    "norm",
    "sqrt",
    "tanh",
    "to_expression",
]
