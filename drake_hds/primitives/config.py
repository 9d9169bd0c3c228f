"""Typed configurations of the movement primitives (paper Section II).

Every MP takes its parameters from one of these dataclasses: goal, gains, normalisation ranges,
prediction and responsibility model. The fields are plain (floats, strings, lists), so that a
skill spec can list MPs in YAML and load them with ``pydrake.common.yaml.yaml_load_typed``;
the responsibility model is a tagged union (``responsibility: !SigmoidResponsibility {...}``).

Each config has a ``validate()`` method that raises one :class:`ValueError` naming the key and
what was expected; the primitives call it in their constructor and never modify the config.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

# --------------------------------------------------------------------------------------------
# Validation helpers. Each raises ValueError("<where>.<key>: expected ..., got ...").


def _fail(where: str, key: str, expected: str, got) -> None:
    raise ValueError(f"{where}.{key}: expected {expected}, got {got!r}")


def _check_positive(where: str, key: str, value) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        _fail(where, key, "a finite number > 0", value)


def _check_unit_interval(where: str, key: str, value) -> None:
    if not isinstance(value, (int, float)) or not (0.0 <= value <= 1.0):
        _fail(where, key, "a number in [0, 1]", value)


def _check_vector(where: str, key: str, value, size: int | None = None) -> None:
    ok = isinstance(value, Sequence) and not isinstance(value, str) and len(value) > 0
    ok = ok and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)
    if not ok:
        _fail(where, key, "a non-empty list of finite numbers", value)
    if size is not None and len(value) != size:
        _fail(where, key, f"a list of {size} numbers", value)


def _check_matrix(where: str, key: str, value, cols: int | None = None) -> None:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) == 0:
        _fail(where, key, "a non-empty list of lists of numbers", value)
    for i, row in enumerate(value):
        _check_vector(where, f"{key}[{i}]", row, cols if cols is not None else len(value[0]))


# --------------------------------------------------------------------------------------------
# Prediction and prediction error.


@dataclass
class PredictionConfig:
    """The MP's prediction y_hat and prediction error p.

    Continuous-time form of the paper's y_hat = y + dt * ydot (see
    :class:`~drake_hds.primitives.movement_primitive.MovementPrimitive`)::

        d(y_hat)/dt = a * ydot_des + (1 - a) * ydot + (y - y_hat) / time_constant
        p           = min(1, |y - y_hat| / error_scale)

    Attributes:
        time_constant: T_p [s], the look-ahead of the prediction; plays the role of the paper's
            control step dt (the steady prediction error is T_p times the velocity mismatch,
            and a jump of y decays with time constant T_p).
        error_scale: |y - y_hat| (units of y) at which p reaches 1.
    """

    time_constant: float = 0.05
    error_scale: float = 0.02

    def validate(self, where: str = "prediction") -> None:
        _check_positive(where, "time_constant", self.time_constant)
        _check_positive(where, "error_scale", self.error_scale)


# --------------------------------------------------------------------------------------------
# Responsibility models: smooth functions of a situation vector s, with values in [0, 1].


@dataclass
class ConstantResponsibility:
    """r = value: the MP is responsible regardless of the situation."""

    value: float = 1.0

    def validate(self, where: str = "responsibility") -> None:
        _check_unit_interval(where, "value", self.value)

    def situation_size(self) -> int:
        return 0


@dataclass
class GaussianMixtureResponsibility:
    """r = min(1, sum_k weights[k] * exp(-1/2 sum_d ((s_d - centers[k][d]) / widths[k][d])^2)).

    An unnormalised Gaussian mixture over the situation vector s, for example the object
    position in the robot base frame: the paper approximates the arm's workspace by a GMM, so
    that the MP is responsible only while the object is within reach.

    Attributes:
        source: "situation" (the ``situation`` input port) or "task_state" (the MP's own y).
        centers: K lists of the situation's dimension.
        widths: K lists of standard deviations (same shape as centers, each > 0).
        weights: K peak values in (0, 1]; empty means 1 for each component.
    """

    source: str = "situation"
    centers: list[list[float]] = field(default_factory=list)
    widths: list[list[float]] = field(default_factory=list)
    weights: list[float] = field(default_factory=list)

    def validate(self, where: str = "responsibility") -> None:
        _check_source(where, self.source)
        _check_matrix(where, "centers", self.centers)
        dim = len(self.centers[0])
        _check_matrix(where, "widths", self.widths, cols=dim)
        if len(self.widths) != len(self.centers):
            _fail(where, "widths", f"{len(self.centers)} rows (one per center)", self.widths)
        for k, row in enumerate(self.widths):
            for d, w in enumerate(row):
                _check_positive(where, f"widths[{k}][{d}]", w)
        if self.weights:
            _check_vector(where, "weights", self.weights, len(self.centers))
            for k, w in enumerate(self.weights):
                if not 0.0 < w <= 1.0:
                    _fail(where, f"weights[{k}]", "a number in (0, 1]", w)

    def situation_size(self) -> int:
        return len(self.centers[0])


@dataclass
class SigmoidResponsibility:
    """r = 1 / (1 + exp(-steepness * (direction . s - threshold))).

    A smooth switch on one linear feature of the situation, for example the vertical component
    of the object's up axis (upright: near 1, lying flat: near 0) or the object's height.

    Attributes:
        source: "situation" (the ``situation`` input port) or "task_state" (the MP's own y).
        direction: the feature's weights, of the situation's dimension.
        threshold: the feature value at which r = 1/2.
        steepness: slope factor (units of 1/feature); negative values invert the switch.
    """

    source: str = "situation"
    direction: list[float] = field(default_factory=list)
    threshold: float = 0.0
    steepness: float = 10.0

    def validate(self, where: str = "responsibility") -> None:
        _check_source(where, self.source)
        _check_vector(where, "direction", self.direction)
        if not isinstance(self.threshold, (int, float)) or not math.isfinite(self.threshold):
            _fail(where, "threshold", "a finite number", self.threshold)
        if (
            not isinstance(self.steepness, (int, float))
            or not math.isfinite(self.steepness)
            or self.steepness == 0
        ):
            _fail(where, "steepness", "a finite non-zero number", self.steepness)

    def situation_size(self) -> int:
        return len(self.direction)


@dataclass
class ReachResponsibility:
    """r = 1 / (1 + exp((|s - center| - (reach - margin)) / softness)).

    Whether the arm reaches the situation's point s (a body position in the world): a smooth
    step that falls from 1 to 0 as the point's distance from the arm's shoulder passes the
    arm's reach less ``margin``. The reach is the arm's, not a region written for a scene:
    where ``center`` and ``reach`` are not given, the skill builder measures them on the plant
    (:func:`drake_hds.skills.build.measure_reach`): ``center`` is the world position of the
    ``shoulder`` frame's origin (a point that the joints do not move, such as the WAM's
    ``arm::wam_link1``, where its first two axes meet) and ``reach`` the largest distance from
    it to the ``tool`` frame's origin over every configuration within the joint limits.

    Attributes:
        source: "situation" (the ``situation`` input port) or "task_state" (the MP's own y).
        shoulder: the frame at the centre of the reach, ``"<model>::<frame>"``.
        tool: the frame that must reach the point (the hand's grasp centre).
        margin: how much nearer than the full stretch the point must be [m] (the approach
            distance of the skill and the stretch that a grasp posture cannot use); may be
            negative for a point that the tool only needs to come near.
        softness: the width of the step [m] (r = 0.27 and 0.73 at +-softness).
        center: the shoulder's world position [m] (3); empty: measured.
        reach: the arm's reach [m]; 0: measured.
    """

    source: str = "situation"
    shoulder: str = ""
    tool: str = ""
    margin: float = 0.0
    softness: float = 0.02
    center: list[float] = field(default_factory=list)
    reach: float = 0.0

    def validate(self, where: str = "responsibility") -> None:
        _check_source(where, self.source)
        if not self.center or not self.reach:
            for key in ("shoulder", "tool"):
                value = getattr(self, key)
                if not isinstance(value, str) or "::" not in value:
                    _fail(where, key, "a frame '<model>::<frame>' (or center and reach)", value)
        if not isinstance(self.margin, (int, float)) or not math.isfinite(self.margin):
            _fail(where, "margin", "a finite number", self.margin)
        _check_positive(where, "softness", self.softness)
        if self.center:
            _check_vector(where, "center", self.center, 3)
        if self.reach:
            _check_positive(where, "reach", self.reach)

    @property
    def measured(self) -> bool:
        """Whether ``center`` and ``reach`` are known (given, or filled in by the builder)."""
        return bool(self.center) and bool(self.reach)

    def situation_size(self) -> int:
        return 3


ResponsibilityConfig = (
    ConstantResponsibility | GaussianMixtureResponsibility | SigmoidResponsibility
    | ReachResponsibility
)


def _check_source(where: str, source) -> None:
    if source not in ("situation", "task_state"):
        _fail(where, "source", "'situation' or 'task_state'", source)


def _check_responsibility(where: str, responsibility) -> None:
    if not isinstance(
        responsibility,
        (ConstantResponsibility, GaussianMixtureResponsibility, SigmoidResponsibility,
         ReachResponsibility),
    ):
        _fail(
            where,
            "responsibility",
            "ConstantResponsibility, GaussianMixtureResponsibility, SigmoidResponsibility or "
            "ReachResponsibility",
            responsibility,
        )
    responsibility.validate(f"{where}.responsibility")


def _check_goal_reference(where: str, config) -> None:
    if config.goal_reference not in ("fixed", "latched"):
        _fail(where, "goal_reference", "'fixed' or 'latched'", config.goal_reference)
    _check_positive(where, "latch_time_constant", config.latch_time_constant)


def _check_common(where: str, config, num_y: int) -> None:
    if not isinstance(config.name, str) or not config.name:
        _fail(where, "name", "a non-empty string", config.name)
    _check_positive(where, "goal_range", config.goal_range)
    if not isinstance(config.prediction, PredictionConfig):
        _fail(where, "prediction", "a PredictionConfig", config.prediction)
    config.prediction.validate(f"{where}.prediction")
    _check_responsibility(where, config.responsibility)
    r = config.responsibility
    if getattr(r, "source", None) == "task_state" and r.situation_size() != num_y:
        _fail(
            f"{where}.responsibility",
            "source",
            f"a model of dimension {num_y} (the size of y) when source is 'task_state'",
            r.situation_size(),
        )


# --------------------------------------------------------------------------------------------
# Primitive kinds.


@dataclass
class AvoidBox:
    """A box in the task coordinates that a linear attractor's flow goes around, not through.

    For a position relative to an object (e.g. the hand in the book's frame), the box is the
    region where the hand would strike the object: an approach from a pose above it (after
    the object slipped from the hand) must pass the object's edge before it descends. With
    delta = y - center, the point of the box nearest to y is center + clip(delta, -h, h), and
    o = delta - clip(delta, -h, h) is the vector from it to y (o = 0 inside the box). Within
    ``influence`` of the box, the attractor's velocity loses its part towards the box::

        w        = max(0, 1 - |o|^2 / influence^2)
        ydot_des = f - w min(0, f . o) o / |o|^2

    On the box's surface (w = 1) no velocity points into it, so the flow slides along the face
    towards the goal; beyond ``influence`` the flow is the plain attractor. Inside the box
    (o = 0) the flow is not changed, and it leaves the box on its straight line. The goal must
    lie at least ``influence`` outside the box, so that the attractor converges to it as
    without the box. A flow exactly opposed to the face normal stops on the face (the
    modulation's known saddle); an approach from above towards a goal beside the box is not
    such a case.

    Attributes:
        center: the box's centre, in units of y.
        half_extents: its half sizes along each coordinate (> 0).
        influence: the distance from the box within which the flow is changed (> 0).
    """

    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    half_extents: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])
    influence: float = 0.03

    def validate(self, where: str, num_y: int, goal: Sequence[float] | None) -> None:
        _check_vector(where, "avoid.center", self.center, num_y)
        _check_vector(where, "avoid.half_extents", self.half_extents, num_y)
        if any(h <= 0 for h in self.half_extents):
            _fail(where, "avoid.half_extents", "half sizes > 0", self.half_extents)
        _check_positive(where, "avoid.influence", self.influence)
        if goal is not None:
            outside = [abs(g - c) - h
                       for g, c, h in zip(goal, self.center, self.half_extents, strict=True)]
            gap = math.sqrt(sum(max(0.0, d) ** 2 for d in outside))
            if gap < self.influence * (1.0 - 1e-9):
                _fail(where, "goal", f"a goal at least avoid.influence = {self.influence:g} "
                      f"outside the avoided box (it is {gap:.3g} outside)", list(goal))


@dataclass
class LinearAttractorConfig:
    """Linear attractor with velocity saturation (the MPs of the paper's experiments).

    ydot_des = K (y* - y) * min(1, v_max / |K (y* - y)|),  g = min(1, |y* - y| / goal_range).

    The goal is either fixed in the task coordinate (``goal_reference: fixed``, y* = ``goal``;
    for a coordinate relative to an object it follows the object), or latched
    (``goal_reference: latched``, y* = y_L + ``goal``): y_L is the value of y when the
    activation rises. It is continuous state that tracks y while the MP is off and freezes as
    it comes on, dy_L/dt = (1 - a) (y - y_L) / latch_time_constant; the hand moves a little
    during the activation's rise (about a ramp time times the speed, 1-2 cm for Lift), and
    y_L takes part of that. "18 cm above where the hand was when Lift came on" is a latched
    goal (0, 0, 0.18) on the hand position in the table frame.

    Attributes:
        name: the system's name.
        goal: y* (``fixed``) or the offset y* - y_L (``latched``), units of y.
        goal_reference: ``"fixed"`` or ``"latched"``.
        latch_time_constant: T_L [s] of the latch (``latched`` only).
        gain: K [1/s].
        max_speed: v_max, bound on |ydot_des| (units of y per second).
        goal_range: |y* - y| at which g = 1 (for a reaching MP: the reaching range).
        prediction: the prediction y_hat and prediction error p.
        responsibility: the responsibility model.
        avoid: null, or a box the flow goes around (:class:`AvoidBox`; fixed goals only).
    """

    name: str = "linear_attractor"
    goal: list[float] = field(default_factory=list)
    goal_reference: str = "fixed"
    latch_time_constant: float = 0.02
    gain: float = 2.0
    max_speed: float = 0.3
    goal_range: float = 1.0
    prediction: PredictionConfig = field(default_factory=PredictionConfig)
    responsibility: ResponsibilityConfig = field(default_factory=ConstantResponsibility)
    avoid: AvoidBox | None = None

    def validate(self, where: str = "LinearAttractorConfig") -> None:
        _check_vector(where, "goal", self.goal)
        _check_goal_reference(where, self)
        _check_positive(where, "gain", self.gain)
        _check_positive(where, "max_speed", self.max_speed)
        _check_common(where, self, len(self.goal))
        if self.avoid is not None:
            if self.goal_reference != "fixed":
                _fail(where, "avoid", "null with goal_reference 'latched' (the box is fixed "
                      "in the coordinates, a latched goal is not)", self.avoid)
            self.avoid.validate(where, len(self.goal), self.goal)


@dataclass
class OrientationAttractorConfig:
    """Linear attractor on an orientation, with angular-velocity saturation.

    y is the unit quaternion (w, x, y, z) of R_AB (for instance the hand in the object frame,
    :class:`~drake_hds.primitives.task_coordinates.RelativeOrientation`), ydot the angular
    velocity w_AB_A::

        e        = rotation vector of R_AG R_AB^T (axis times angle, in A)
        ydot_des = K e * min(1, w_max / |K e|),    g = min(1, |e| / goal_range)

    As for :class:`LinearAttractorConfig`, the goal is fixed (R_AG = ``goal``) or latched
    (R_AG = ``goal`` R_AL, the rotation ``goal`` applied in A's axes to the orientation R_AL
    that B had when the activation rose; the quaternion q_L tracks y while the MP is off,
    dq_L/dt = (1 - a) (y - q_L) / latch_time_constant with y's sign taken nearest to q_L).
    A latched identity goal holds the orientation the hand had.

    Attributes:
        name: the system's name.
        goal: the quaternion (w, x, y, z) of R_AG, or of the offset (normalised by the
            primitive).
        goal_reference: ``"fixed"`` or ``"latched"``.
        latch_time_constant: T_L [s] of the latch (``latched`` only).
        gain: K [1/s]; max_speed: w_max [rad/s].
        goal_range: angle [rad] at which g = 1.
        prediction: as for every MP; error_scale is an angle [rad].
        responsibility: as for every MP.
    """

    name: str = "orientation_attractor"
    goal: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    goal_reference: str = "fixed"
    latch_time_constant: float = 0.02
    gain: float = 2.0
    max_speed: float = 1.0
    goal_range: float = math.pi
    prediction: PredictionConfig = field(
        default_factory=lambda: PredictionConfig(time_constant=0.05, error_scale=0.1)
    )
    responsibility: ResponsibilityConfig = field(default_factory=ConstantResponsibility)

    def validate(self, where: str = "OrientationAttractorConfig") -> None:
        _check_vector(where, "goal", self.goal, 4)
        if math.sqrt(sum(v * v for v in self.goal)) < 1e-9:
            _fail(where, "goal", "a non-zero quaternion (w, x, y, z)", self.goal)
        _check_goal_reference(where, self)
        _check_positive(where, "gain", self.gain)
        _check_positive(where, "max_speed", self.max_speed)
        _check_common(where, self, 4)


@dataclass
class DmpConfig:
    """Discrete dynamic movement primitive (Ijspeert et al. 2013), per dimension of y::

        tau dz/dt = a [alpha_z (beta_z (y* - y) - z) + f(x)]      transformation system
        tau dx/dt = -a alpha_x x                                  canonical system
        ydot_des  = z / tau
        f(x)      = sum_i psi_i(x) w_i / sum_i psi_i(x) * x * (y* - y0) / (demo_goal - demo_start)

    with basis functions psi_i(x) = exp(-h_i (x - c_i)^2), centres c_i = exp(-alpha_x i/(N-1))
    and widths set from the centre spacing. Build one from a demonstration with
    :func:`drake_hds.primitives.dmp.fit_dmp`.

    Attributes:
        name: the system's name.
        goal: y*, the goal (units of y).
        duration: tau [s], the movement duration.
        alpha_z, beta_z: transformation-system gains (critically damped for beta_z = alpha_z/4).
        alpha_x: canonical-system decay; x(tau) = exp(-alpha_x) at the end of the movement.
        weights: one list of N basis weights per dimension of y.
        demo_start, demo_goal: the demonstration's start and goal, for the amplitude scaling;
            a dimension whose demonstration amplitude is below 1e-9 is not scaled.
        goal_range: |y* - y| at which the distance part of g is 1.
        prediction, responsibility: as for every MP.
    """

    name: str = "dmp"
    goal: list[float] = field(default_factory=list)
    duration: float = 1.0
    alpha_z: float = 25.0
    beta_z: float = 6.25
    alpha_x: float = 4.0
    weights: list[list[float]] = field(default_factory=list)
    demo_start: list[float] = field(default_factory=list)
    demo_goal: list[float] = field(default_factory=list)
    goal_range: float = 1.0
    prediction: PredictionConfig = field(default_factory=PredictionConfig)
    responsibility: ResponsibilityConfig = field(default_factory=ConstantResponsibility)

    def validate(self, where: str = "DmpConfig") -> None:
        _check_vector(where, "goal", self.goal)
        n = len(self.goal)
        for key in ("duration", "alpha_z", "beta_z", "alpha_x"):
            _check_positive(where, key, getattr(self, key))
        _check_matrix(where, "weights", self.weights)
        if len(self.weights) != n:
            _fail(where, "weights", f"{n} rows (one per dimension of goal)", self.weights)
        _check_vector(where, "demo_start", self.demo_start, n)
        _check_vector(where, "demo_goal", self.demo_goal, n)
        _check_common(where, self, n)


@dataclass
class FingersConfig:
    """Fingers Open / Fingers Close: a saturated linear attractor on finger joint angles.

    Fingers Open has the plain attractor goal distance. Fingers Close aims at ``goal`` (a
    posture closed beyond the object, so that contact builds up force) and its goal distance
    includes the measured grasping force F::

        g_q = min(1, |y* - y| / goal_range)
        g_F = max(0, 1 - F / grasp_force)
        g   = g_F * (1 - position_weight * (1 - g_q))      (Fingers Close)

    so g reaches 0 only with the grasping force, and falls with the finger closure before
    contact. Its prediction error adds a force term: the MP expects the force to be kept once
    it is built up; a drop of the force below the low-pass filtered force F_hat
    (dF_hat/dt = (F - F_hat) / force_time_constant) is an error::

        p = min(1, max(p_y, (F_hat - F) / (force_error_fraction * grasp_force)))

    With ``load_error_scale``, Close also expects to keep the load it holds: L, the upward
    force of the fingers on the object (the object's weight once it is lifted), against its
    expected load L_hat, which follows a rising L quickly and lets go of a falling one slowly
    (dL_hat/dt = max(0, L - L_hat) / load_rise_time_constant + min(0, L - L_hat) /
    load_release_time_constant). A slip drops L while the fingers still squeeze: the object
    slides down through them onto the table, so F hardly changes but L falls::

        p = min(1, max(p_y, p_F, (L_hat - L) / load_error_scale))

    Attributes:
        name: the system's name.
        goal: y*, the finger joint angles to move to [rad].
        gain: K [1/s]; max_speed: v_max [rad/s].
        goal_range: |y* - y| at which g_q = 1 [rad] (the opening range of the hand).
        grasp_force: F at which the Close MP's goal is reached [N] (Close only).
        position_weight: share of g that the finger closure removes before contact, in [0, 1).
        force_time_constant: T_F [s] of the expected force F_hat (Close only).
        force_error_fraction: force drop, as a fraction of grasp_force, at which p = 1.
        load_error_scale: drop of the held load L [N] at which p = 1 (Close only); null:
            p does not read the load. Below the object's weight, so that losing it makes
            p = 1, and above the load's swings while the arm accelerates it.
        load_rise_time_constant: [s] with which L_hat follows a rising L (Close only, with
            load_error_scale): short, so that an object that slips soon after the lift has
            its load expected, yet longer than the load's overshoot at lift-off, so that
            L_hat stays below it.
        load_release_time_constant: [s] with which L_hat lets go of a falling L: long, since
            a slipping object sheds only part of its load at once (it hangs on the fingers'
            kinetic friction, then stands on the table), and p must stay up long enough to
            switch Close off.
        prediction, responsibility: as for every MP. Being stopped by the object is what
            Close expects, so its default error_scale (0.1 rad) is large against
            T_p * max_speed and its p is driven by the force term.
    """

    name: str = "fingers"
    goal: list[float] = field(default_factory=list)
    gain: float = 4.0
    max_speed: float = 1.5
    goal_range: float = 2.0
    grasp_force: float = 10.0
    position_weight: float = 0.5
    force_time_constant: float = 0.2
    force_error_fraction: float = 0.5
    load_error_scale: float | None = None
    load_rise_time_constant: float = 0.1
    load_release_time_constant: float = 0.5
    prediction: PredictionConfig = field(
        default_factory=lambda: PredictionConfig(time_constant=0.05, error_scale=0.1)
    )
    responsibility: ResponsibilityConfig = field(default_factory=ConstantResponsibility)

    def validate(self, where: str = "FingersConfig") -> None:
        _check_vector(where, "goal", self.goal)
        for key in ("gain", "max_speed", "grasp_force", "force_time_constant",
                    "load_rise_time_constant", "load_release_time_constant"):
            _check_positive(where, key, getattr(self, key))
        if not isinstance(self.position_weight, (int, float)) or not (
            0.0 <= self.position_weight < 1.0
        ):
            _fail(where, "position_weight", "a number in [0, 1)", self.position_weight)
        _check_positive(where, "force_error_fraction", self.force_error_fraction)
        if self.load_error_scale is not None:
            _check_positive(where, "load_error_scale", self.load_error_scale)
        _check_common(where, self, len(self.goal))

    def as_attractor(self) -> LinearAttractorConfig:
        """The attractor part of this config."""
        return LinearAttractorConfig(
            name=self.name,
            goal=list(self.goal),
            gain=self.gain,
            max_speed=self.max_speed,
            goal_range=self.goal_range,
            prediction=self.prediction,
            responsibility=self.responsibility,
        )


__all__ = [
    "AvoidBox",
    "ConstantResponsibility",
    "DmpConfig",
    "FingersConfig",
    "GaussianMixtureResponsibility",
    "LinearAttractorConfig",
    "OrientationAttractorConfig",
    "PredictionConfig",
    "ResponsibilityConfig",
    "ReachResponsibility",
    "SigmoidResponsibility",
]
