"""The laws of a movement primitive's parts: which kernels, with which constants.

A :class:`~drake_hds.primitives.MovementPrimitive` is one or more *parts*, each a dynamical
system on one task coordinate (paper Eq. 1) with its goal distance, responsibility and
prediction error. A part's law holds the constants of its config (validated, never modified)
and calls its kernels (:mod:`drake_hds.primitives.kernels`):

- :class:`LinearAttractorLaw`: the saturated linear attractor of the paper's experiments, with
  an optional latched goal and avoided box (:class:`~drake_hds.primitives.LinearAttractorConfig`;
  Fingers Open is one on the finger joints);
- :class:`FingersCloseLaw`: the attractor whose goal distance and prediction error read the
  grasping force and the held load (:class:`~drake_hds.primitives.FingersConfig`);
- :class:`OrientationAttractorLaw`: the attractor on an orientation, y a quaternion and ydot an
  angular velocity (:class:`~drake_hds.primitives.OrientationAttractorConfig`);
- :class:`DmpLaw`: a discrete dynamic movement primitive (:class:`~drake_hds.primitives.DmpConfig`).

:func:`make_law` picks the law of a config. A law is bound to a scalar type with
:meth:`PartLaw.bind`, which returns the three calls a system makes per part (command,
signals, advance), with the constants converted once for the kernels of that type.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_hds import kernel as km
from drake_hds.primitives import kernels as k
from drake_hds.primitives.config import (
    ConstantResponsibility,
    DmpConfig,
    FingersConfig,
    GaussianMixtureResponsibility,
    LinearAttractorConfig,
    OrientationAttractorConfig,
    ResponsibilityConfig,
    SigmoidResponsibility,
)

_MIN_AMPLITUDE = 1e-9


def _data(T, values) -> np.ndarray:
    """Constants for the kernels of scalar type T: a float array, or an object array of
    Python floats."""
    array = np.ascontiguousarray(values, dtype=float)
    return array if T is float else array.astype(object)


class Responsibility:
    """r(s) of a responsibility config (:mod:`drake_hds.primitives.config`).

    Attributes:
        source: ``"situation"`` (the primitive's ``situation`` input), ``"task_state"`` (the
            part's own y) or ``"none"`` (a constant).
        size: the size of s that it reads (0 for a constant).
    """

    def __init__(self, config: ResponsibilityConfig):
        config.validate()
        self.size = config.situation_size()
        self.source = getattr(config, "source", "situation") if self.size else "none"
        centers = np.zeros((0, 0))
        inv_widths = np.zeros((0, 0))
        weights = np.zeros(0)
        direction = np.zeros(0)
        threshold = steepness = value = 0.0
        if isinstance(config, ConstantResponsibility):
            kind, value = k.CONSTANT, float(config.value)
        elif isinstance(config, GaussianMixtureResponsibility):
            kind = k.GAUSSIAN_MIXTURE
            centers = np.asarray(config.centers, dtype=float)
            inv_widths = 1.0 / np.asarray(config.widths, dtype=float)
            weights = (np.asarray(config.weights, dtype=float) if config.weights
                       else np.ones(len(centers)))
        elif isinstance(config, SigmoidResponsibility):
            kind = k.SIGMOID
            direction = np.asarray(config.direction, dtype=float)
            threshold, steepness = float(config.threshold), float(config.steepness)
        else:  # pragma: no cover - validate() rejects other types first.
            raise ValueError(f"responsibility: unknown model {config!r}")
        self._kind = kind
        self._arrays = (centers, inv_widths, weights, direction)
        self._scalars = (threshold, steepness, value)

    def bind(self, T):
        """r(s) for kernels of scalar type T (s: a vector of T, empty for a constant)."""
        kernel = km.for_scalar(k.responsibility, T)
        arrays = tuple(_data(T, a) for a in self._arrays)
        kind, (threshold, steepness, value) = self._kind, self._scalars
        empty = km.scalar_array(T, 0)

        def evaluate(s=None):
            return kernel(kind, empty if s is None else s, *arrays, threshold, steepness,
                          value)

        return evaluate


@dataclass(frozen=True)
class BoundLaw:
    """A law's calls for one scalar type (see :meth:`PartLaw.bind`):

    - ``command(goal, y, x, out)``: ydot_des (m) into ``out``;
    - ``signals(goal, y, x, r, grasp, out)``: (g, r, p) into ``out``, given r;
    - ``advance(goal, y, ydot, x, a, cmd, grasp, dt, out)``: the state's rates (dt 0) or its
      next value (dt > 0) into ``out``.
    """

    command: object
    signals: object
    advance: object


class PartLaw:
    """The equations of one part; see the module docstring.

    Attributes:
        name: the config's name (for messages).
        num_y, num_ydot: sizes of y and ydot (m = n but for orientations).
        num_ds: size of the DS state after y_hat in the part's state.
        goal: the default goal y* (n), normalised for an orientation.
        reads_grasp: whether the part reads the grasp input [F, L].
        command_reads_y: whether ydot_des reads y (a DMP's does not).
        command_reads_state: whether ydot_des reads the part's state (latched goals, DMPs).
        advance_reads_goal: whether the advance reads the goal (a DMP's does).
        responsibility: the part's :class:`Responsibility`.
    """

    num_ds: int = 0
    reads_grasp: bool = False
    command_reads_y: bool = True
    command_reads_state: bool = False
    advance_reads_goal: bool = False

    def __init__(self, config):
        self.name = config.name
        self.goal = np.asarray(config.goal, dtype=float)
        self.num_y = len(self.goal)
        self.num_ydot = self.num_y
        self.responsibility = Responsibility(config.responsibility)
        self.time_constant = float(config.prediction.time_constant)
        self.error_scale = float(config.prediction.error_scale)

    @property
    def num_states(self) -> int:
        return self.num_y + self.num_ds

    def initial_ds(self, y: np.ndarray, grasp: Sequence[float] | None) -> list[float]:
        """The DS state at initialisation, for the measured y (and grasp [F, L])."""
        return []

    def bind(self, T) -> BoundLaw:  # pragma: no cover - every law overrides it
        raise NotImplementedError


class LinearAttractorLaw(PartLaw):
    """ydot_des = sat(K (y* - y)), g = min(1, |y* - y| / goal_range) (see
    :class:`~drake_hds.primitives.LinearAttractorConfig`). A latched goal keeps y_L (n) as DS
    state: y* = y_L + goal, dy_L/dt = (1 - a) (y - y_L) / T_L."""

    def __init__(self, config: LinearAttractorConfig):
        config.validate()
        super().__init__(config)
        self.latched = config.goal_reference == "latched"
        self.num_ds = self.num_y if self.latched else 0
        self.command_reads_state = self.latched
        avoid = config.avoid
        self._k = [
            config.gain, config.max_speed, 1.0 / config.goal_range, self.time_constant,
            1.0 / self.error_scale, 1.0 if self.latched else 0.0,
            1.0 / config.latch_time_constant, 0.0 if avoid is None else 1.0,
            0.0 if avoid is None else 1.0 / avoid.influence ** 2,
        ]
        self._box = (np.zeros(0) if avoid is None
                     else np.concatenate([avoid.center, avoid.half_extents]).astype(float))

    def initial_ds(self, y, grasp):
        return [float(v) for v in y] if self.latched else []

    def bind(self, T) -> BoundLaw:
        command = km.for_scalar(k.attractor_command, T)
        signals = km.for_scalar(k.attractor_signals, T)
        advance = km.for_scalar(k.attractor_advance, T)
        data, box = _data(T, self._k), _data(T, self._box)
        return BoundLaw(
            command=lambda goal, y, x, out: command(goal, y, x, data, box, out),
            signals=lambda goal, y, x, r, grasp, out: signals(goal, y, x, data, r, out),
            advance=lambda goal, y, ydot, x, a, cmd, grasp, dt, out: advance(
                y, ydot, x, a, cmd, data, dt, out),
        )


class FingersCloseLaw(LinearAttractorLaw):
    """Fingers Close: the attractor on the finger joints whose g and p read the grasping force
    F and the held load L (input ``grasp`` = [F, L]; see
    :class:`~drake_hds.primitives.FingersConfig`)::

        g_q = min(1, |y* - y| / goal_range),  g_F = max(0, 1 - F / grasp_force)
        g   = g_F (1 - position_weight (1 - g_q))
        dF_hat/dt = (F - F_hat) / force_time_constant
        p   = min(1, max(|y - y_hat| / error_scale, (F_hat - F) / (force_error_fraction F_g),
                         (L_hat - L) / load_error_scale))

    the last term only with ``load_error_scale``, L_hat following a rising L with
    ``load_rise_time_constant`` and a falling one with ``load_release_time_constant``. DS state:
    [F_hat; L_hat (with load_error_scale)], started at the measured F and L.
    """

    reads_grasp = True

    def __init__(self, config: FingersConfig):
        config.validate()
        super().__init__(config.as_attractor())
        self.name = config.name
        self.reads_load = config.load_error_scale is not None
        self.num_ds = 2 if self.reads_load else 1
        self._k = self._k + [
            1.0 / config.grasp_force, config.position_weight, 1.0 / config.force_time_constant,
            1.0 / (config.force_error_fraction * config.grasp_force),
            1.0 if self.reads_load else 0.0,
            1.0 / config.load_error_scale if self.reads_load else 0.0,
            1.0 / config.load_rise_time_constant, 1.0 / config.load_release_time_constant,
        ]

    def initial_ds(self, y, grasp):
        if grasp is None:
            raise ValueError(f"{self.name}: the initial state needs the measured grasp [F, L]")
        return [float(grasp[0])] + ([float(grasp[1])] if self.reads_load else [])

    def bind(self, T) -> BoundLaw:
        command = km.for_scalar(k.attractor_command, T)
        signals = km.for_scalar(k.fingers_signals, T)
        advance = km.for_scalar(k.fingers_advance, T)
        data, box = _data(T, self._k), _data(T, self._box)
        return BoundLaw(
            command=lambda goal, y, x, out: command(goal, y, x, data, box, out),
            signals=lambda goal, y, x, r, grasp, out: signals(goal, y, x, data, r, grasp, out),
            advance=lambda goal, y, ydot, x, a, cmd, grasp, dt, out: advance(
                y, ydot, x, a, cmd, data, grasp, dt, out),
        )


class OrientationAttractorLaw(PartLaw):
    """The saturated attractor on an orientation (see
    :class:`~drake_hds.primitives.OrientationAttractorConfig`): y the quaternion (w, x, y, z)
    of R_AB (n = 4), ydot = w_AB_A (m = 3)::

        e = rotation vector of R_AG R_AB^T,  ydot_des = sat(K e),  g = min(1, |e| / goal_range)

    The prediction turns y_hat with the expected angular velocity, d(y_hat)/dt =
    1/2 (0, v_exp) y_hat + (y - y_hat) / T_p, and p = min(1, angle(y, y_hat) / error_scale).
    y and -y are the same orientation; p and e take that into account. A latched goal keeps
    q_L (4) as DS state."""

    def __init__(self, config: OrientationAttractorConfig):
        config.validate()
        super().__init__(config)
        self.goal = self.goal / np.linalg.norm(self.goal)
        self.num_ydot = 3
        self.latched = config.goal_reference == "latched"
        self.num_ds = 4 if self.latched else 0
        self.command_reads_state = self.latched
        self._k = [config.gain, config.max_speed, 1.0 / config.goal_range, self.time_constant,
                   1.0 / self.error_scale, 1.0 if self.latched else 0.0,
                   1.0 / config.latch_time_constant]

    def initial_ds(self, y, grasp):
        return [float(v) for v in y] if self.latched else []

    def bind(self, T) -> BoundLaw:
        command = km.for_scalar(k.orientation_command, T)
        signals = km.for_scalar(k.orientation_signals, T)
        advance = km.for_scalar(k.orientation_advance, T)
        data = _data(T, self._k)

        def scratch(size):
            return km.scalar_array(T, size)

        return BoundLaw(
            command=lambda goal, y, x, out: command(goal, y, x, data, scratch(8), out),
            signals=lambda goal, y, x, r, grasp, out: signals(
                goal, y, x, data, r, scratch(8), out),
            advance=lambda goal, y, ydot, x, a, cmd, grasp, dt, out: advance(
                y, ydot, x, a, cmd, data, scratch(3), dt, out),
        )


def rotation_vector_between(q_from: Sequence[float], q_to: Sequence[float]) -> np.ndarray:
    """Rotation vector (3,) of R_to R_from^T: axis times angle in [0, pi], in the common frame,
    for quaternions (w, x, y, z) of any norm; the unsaturated command of
    :class:`OrientationAttractorLaw` with K = 1 (its kernel)."""
    out = np.zeros(3)
    k.orientation_command(np.asarray(q_to, dtype=float), np.asarray(q_from, dtype=float),
                          np.zeros(4), np.array([1.0, np.inf, 1.0, 1.0, 1.0, 0.0, 1.0]),
                          np.zeros(8), out)
    return out


def dmp_basis(alpha_x: float, num_basis: int) -> tuple[np.ndarray, np.ndarray]:
    """Centres c_i = exp(-alpha_x i / (N - 1)) and widths h_i of the N basis functions.

    psi_i(x) = exp(-h_i (x - c_i)^2) with h_i = 1 / (c_i - c_{i+1})^2 (the last one copies
    its neighbour), so that neighbouring basis functions cross at about exp(-1/4) of their peak.
    """
    if num_basis < 2:
        raise ValueError(f"num_basis: expected an integer >= 2, got {num_basis!r}")
    c = np.exp(-alpha_x * np.arange(num_basis) / (num_basis - 1))
    dc = np.abs(np.diff(c))
    h = 1.0 / np.append(dc, dc[-1]) ** 2
    return c, h


class DmpLaw(PartLaw):
    """Discrete DMP on task coordinates, gated by the activation a (see
    :class:`~drake_hds.primitives.DmpConfig`)::

        tau dz/dt = a [alpha_z (beta_z (y* - y) - z) + f(x)]
        tau dx/dt = -a alpha_x x
        ydot_des  = z / tau
        g         = max(min(1, |y* - y| / goal_range), x)

    y is the *measured* task coordinate, so the DMP keeps the state feedback of Eq. 1. With
    a = 0 the phase and the velocity state stand still. DS state [x (1); z (n); y0 (n)], y0 the
    y at initialisation (for the amplitude scaling of f)."""

    command_reads_y = False
    command_reads_state = True
    advance_reads_goal = True

    def __init__(self, config: DmpConfig):
        config.validate()
        super().__init__(config)
        n = self.num_y
        self.num_ds = 2 * n + 1
        W = np.asarray(config.weights, dtype=float)
        c, h = dmp_basis(float(config.alpha_x), W.shape[1])
        amplitude = np.asarray(config.demo_goal, float) - np.asarray(config.demo_start, float)
        scaled = np.abs(amplitude) > _MIN_AMPLITUDE
        self._W = W
        self._basis = np.concatenate([c, h])
        self._scaling = np.concatenate(
            [scaled.astype(float), np.where(scaled, 1.0 / np.where(scaled, amplitude, 1.0), 0.0)])
        self._k = [config.duration, config.alpha_z, config.beta_z, config.alpha_x,
                   1.0 / config.goal_range, self.time_constant, 1.0 / self.error_scale]

    def initial_ds(self, y, grasp):
        return [1.0] + [0.0] * self.num_y + [float(v) for v in y]

    def bind(self, T) -> BoundLaw:
        command = km.for_scalar(k.dmp_command, T)
        signals = km.for_scalar(k.dmp_signals, T)
        advance = km.for_scalar(k.dmp_advance, T)
        data, W = _data(T, self._k), _data(T, self._W)
        basis, scaling = _data(T, self._basis), _data(T, self._scaling)
        return BoundLaw(
            command=lambda goal, y, x, out: command(x, data, out),
            signals=lambda goal, y, x, r, grasp, out: signals(goal, y, x, data, r, out),
            advance=lambda goal, y, ydot, x, a, cmd, grasp, dt, out: advance(
                goal, y, ydot, x, a, cmd, data, W, basis, scaling, dt, out),
        )

    def forcing(self, x: float, goal: Sequence[float], y0: Sequence[float]) -> np.ndarray:
        """f(x) (n) for the phase x, goal y* and start y0 (floats)."""
        n = self.num_y
        goal, y0 = np.asarray(goal, dtype=float), np.asarray(y0, dtype=float)
        return np.array([k.dmp_forcing(float(x), goal, y0, self._W, self._basis,
                                       self._scaling, j) for j in range(n)])


def make_law(config) -> PartLaw:
    """The law of an attractor, orientation or DMP config. (A :class:`FingersConfig` is
    either hand primitive: Fingers Close is ``FingersCloseLaw(config)``, Fingers Open
    ``LinearAttractorLaw(config.as_attractor())``.)"""
    if isinstance(config, FingersConfig):
        raise ValueError(f"{config.name}: a FingersConfig is FingersCloseLaw(config) or "
                         f"LinearAttractorLaw(config.as_attractor())")
    if isinstance(config, OrientationAttractorConfig):
        return OrientationAttractorLaw(config)
    if isinstance(config, DmpConfig):
        return DmpLaw(config)
    if isinstance(config, LinearAttractorConfig):
        return LinearAttractorLaw(config)
    raise ValueError(f"{getattr(config, 'name', config)}: unsupported primitive config "
                     f"{type(config).__name__}")


__all__ = [
    "BoundLaw",
    "DmpLaw",
    "FingersCloseLaw",
    "LinearAttractorLaw",
    "OrientationAttractorLaw",
    "PartLaw",
    "Responsibility",
    "dmp_basis",
    "make_law",
    "rotation_vector_between",
]
