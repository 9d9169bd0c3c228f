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

:func:`make_law` picks the law of a config. :func:`pack` lays the parts of one primitive out
for the kernels' drivers (:func:`~drake_hds.primitives.kernels.primitive_command`, ...): a
table of integers per part and one flat array of every part's constants.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import drake_hds.primitives.kernels as k
from drake_hds.primitives.config import (
    ConstantResponsibility,
    DmpConfig,
    FingersConfig,
    GaussianMixtureResponsibility,
    LinearAttractorConfig,
    OrientationAttractorConfig,
    ReachResponsibility,
    ResponsibilityConfig,
    SigmoidResponsibility,
)

_MIN_AMPLITUDE = 1e-9


class Responsibility:
    """r(s) of a responsibility config (:mod:`drake_hds.primitives.config`), as the kernel
    :func:`~drake_hds.primitives.kernels.responsibility` reads it.

    Attributes:
        source: ``"situation"`` (the primitive's ``situation`` input), ``"task_state"`` (the
            part's own y) or ``"none"`` (a constant).
        size: the size d of s that it reads (0 for a constant).
        kind: the kernel's code of the model; components: K of a Gaussian mixture.
        model: the model's constants, flat (see the kernel).
    """

    def __init__(self, config: ResponsibilityConfig):
        config.validate()
        self.size = config.situation_size()
        self.source = getattr(config, "source", "situation") if self.size else "none"
        self.components = 0
        if isinstance(config, ConstantResponsibility):
            self.kind, self.model = k.CONSTANT, [float(config.value)]
        elif isinstance(config, GaussianMixtureResponsibility):
            self.kind = k.GAUSSIAN_MIXTURE
            centers = np.asarray(config.centers, dtype=float)
            self.components = len(centers)
            weights = (np.asarray(config.weights, dtype=float) if config.weights
                       else np.ones(len(centers)))
            self.model = np.concatenate([
                centers.ravel(), (1.0 / np.asarray(config.widths, dtype=float)).ravel(),
                weights]).tolist()
        elif isinstance(config, SigmoidResponsibility):
            self.kind = k.SIGMOID
            self.model = [*map(float, config.direction), float(config.threshold),
                          float(config.steepness)]
        elif isinstance(config, ReachResponsibility):
            if not config.measured:
                raise ValueError(
                    f"responsibility: ReachResponsibility: center and reach are measured on "
                    f"the plant by the skill builder (shoulder {config.shoulder!r}, tool "
                    f"{config.tool!r}); give both to use it without one, got {config!r}")
            self.kind = k.REACH
            self.model = [*map(float, config.center), float(config.reach - config.margin),
                          1.0 / float(config.softness)]
        else:  # pragma: no cover - validate() rejects other types first.
            raise ValueError(f"responsibility: unknown model {config!r}")

    def __call__(self, s=None) -> float:
        """r(s) for a float situation s (None for a model that reads none)."""
        s = np.zeros(0) if s is None else np.asarray(s, dtype=float)
        return float(k.responsibility(self.kind, s, np.asarray(self.model, dtype=float),
                                      self.components, self.size))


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

    kind: int = k.LINEAR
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

    def constants(self) -> list[float]:
        """The constants k of the part's kernels (their layout: the kernels' module)."""
        return list(self._k)

    def box(self) -> list[float] | None:
        """An avoided box's [center; half extents], or None."""
        return None

    def dmp_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """A DMP's (W (n x N), basis [c; h] (2 N), scaling [scaled; 1/amplitude] (2 n))."""
        return None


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

    def box(self):
        return self._box.tolist() if self._box.size else None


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

    kind = k.FINGERS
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


class OrientationAttractorLaw(PartLaw):
    """The saturated attractor on an orientation (see
    :class:`~drake_hds.primitives.OrientationAttractorConfig`): y the quaternion (w, x, y, z)
    of R_AB (n = 4), ydot = w_AB_A (m = 3)::

        e = rotation vector of R_AG R_AB^T,  ydot_des = sat(K e),  g = min(1, |e| / goal_range)

    The prediction turns y_hat with the expected angular velocity, d(y_hat)/dt =
    1/2 (0, v_exp) y_hat + (y - y_hat) / T_p, and p = min(1, angle(y, y_hat) / error_scale).
    y and -y are the same orientation; p and e take that into account. A latched goal keeps
    q_L (4) as DS state."""

    kind = k.ORIENTATION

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

    kind = k.DMP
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

    def dmp_arrays(self):
        return self._W, self._basis, self._scaling

    def forcing(self, x: float, goal: Sequence[float], y0: Sequence[float]) -> np.ndarray:
        """f(x) (n) for the phase x, goal y* and start y0 (floats)."""
        n = self.num_y
        goal, y0 = np.asarray(goal, dtype=float), np.asarray(y0, dtype=float)
        return np.array([k.dmp_forcing(float(x), goal, y0, self._W, self._basis,
                                       self._scaling, j) for j in range(n)])


@dataclass(frozen=True)
class PackedParts:
    """The parts of one primitive as the kernels' drivers read them (see :func:`pack`).

    Attributes:
        ints: (P, NUM_INTS) the table of the parts (the columns of
            :mod:`drake_hds.primitives.kernels`).
        data: every part's constants, flat.
        num_states, num_commands, num_goals: the sizes of the state, command and goal
            vectors of the primitive.
    """

    ints: np.ndarray
    data: np.ndarray
    num_states: int
    num_commands: int
    num_goals: int


def pack(parts: Sequence[PartLaw], task_starts: Sequence[int],
         situation_starts: Sequence[int]) -> PackedParts:
    """Lays out the parts of one primitive: part p reads its [y; ydot] at ``task_starts[p]``
    of the task state and its situation at ``situation_starts[p]`` (-1: none); its state,
    command and goal follow those of the parts before it."""
    ints = np.zeros((len(parts), k.NUM_INTS), dtype=np.int64)
    data: list[float] = []

    def put(values) -> int:
        start = len(data)
        data.extend(float(v) for v in np.ravel(values))
        return start

    x0 = c0 = g0 = 0
    for p, part in enumerate(parts):
        row = ints[p]
        row[k.KIND], row[k.N], row[k.M], row[k.NUM_DS] = (
            part.kind, part.num_y, part.num_ydot, part.num_ds)
        row[k.Y0], row[k.S0], row[k.X0], row[k.C0], row[k.G0] = (
            task_starts[p], situation_starts[p], x0, c0, g0)
        constants = part.constants()
        row[k.K0], row[k.K_LEN] = put(constants), len(constants)
        box = part.box()
        row[k.BOX0] = put(box) if box is not None else -1
        r = part.responsibility
        row[k.R_KIND], row[k.R_LEN], row[k.R_K], row[k.R_D] = (
            r.kind, len(r.model), r.components, r.size)
        row[k.R0] = put(r.model)
        row[k.R_SRC] = {"situation": k.FROM_SITUATION, "task_state": k.FROM_TASK_STATE,
                        "none": k.FROM_NOTHING}[r.source]
        dmp = part.dmp_arrays()
        if dmp is not None:
            W, basis, scaling = dmp
            row[k.DMP_N] = W.shape[1]
            row[k.DMP_W0], row[k.DMP_BASIS0], row[k.DMP_SCALING0] = (
                put(W), put(basis), put(scaling))
        x0 += part.num_states
        c0 += part.num_ydot
        g0 += part.num_y
    return PackedParts(ints=ints, data=np.array(data, dtype=float), num_states=x0,
                       num_commands=c0, num_goals=g0)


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
    "DmpLaw",
    "FingersCloseLaw",
    "LinearAttractorLaw",
    "OrientationAttractorLaw",
    "PackedParts",
    "PartLaw",
    "Responsibility",
    "dmp_basis",
    "make_law",
    "pack",
    "rotation_vector_between",
]
