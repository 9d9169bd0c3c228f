"""The MP interface and the linear attractor, on a small Drake plant.

The plant: two point masses in a horizontal plane, a "hand" driven by generalized forces and a
free "object", each on a PlanarJoint of a continuous MultibodyPlant. The task coordinate is the
hand position relative to the object, y = p_H - p_O (the planar analogue of the paper's
"XYZ Hand-Object"), computed here from the plant state. The hand is driven by the single-task
form of paper Eq. 2 (J = [I 0], W_y = a): the MP's activation really gates its command.
"""

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PlanarJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource, VectorLogSink
from scipy.special import expit
from scipy.stats import multivariate_normal

from drake_hds.errors import SimulationDivergedError
from drake_hds.primitives import (
    AvoidBox,
    ConstantResponsibility,
    DmpConfig,
    FingersConfig,
    GaussianMixtureResponsibility,
    LinearAttractorConfig,
    LinearAttractorPrimitive,
    PredictionConfig,
    SigmoidResponsibility,
    connect_task_state,
)

MASS = 2.0  # kg, hand and object
K_V = 40.0  # 1/s, velocity-tracking gain of the test controller (a_y = -K_V (ydot - ydot_des))
LAMBDA = 1e-3  # regularisation of the weighted pseudo-inverse (Eq. 2)
D_NULL = 5.0  # 1/s, null-space damping


class RelativePosition(LeafSystem):
    """y = p_H - p_O and ydot = v_H - v_O (planar x, y) from the plant state."""

    def __init__(self, plant, hand_joint, object_joint):
        super().__init__()
        nq = plant.num_positions()
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._qh = hand_joint.position_start()
        self._qo = object_joint.position_start()
        self._vh = nq + hand_joint.velocity_start()
        self._vo = nq + object_joint.velocity_start()
        self.DeclareVectorOutputPort("y", 2, self._calc_y)
        self.DeclareVectorOutputPort("ydot", 2, self._calc_ydot)

    def _calc_y(self, context, output):
        x = self._state.Eval(context)
        output.SetFromVector(x[self._qh : self._qh + 2] - x[self._qo : self._qo + 2])

    def _calc_ydot(self, context, output):
        x = self._state.Eval(context)
        output.SetFromVector(x[self._vh : self._vh + 2] - x[self._vo : self._vo + 2])


class SingleTaskController(LeafSystem):
    """Eq. 2 for one task with J = [I_2 0] on the hand's (x, y) and W_y = w (the object is
    not actuated, its generalized forces stay 0):

    tau_xy = m [c K_V (ydot_des - ydot) - (1 - c) D_NULL v_xy],  c = w / (w + LAMBDA),
    tau_theta = -m 0.01 D_NULL omega.
    """

    def __init__(self, plant, hand_joint):
        super().__init__()
        nq = plant.num_positions()
        self._nv = plant.num_velocities()
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._command = self.DeclareVectorInputPort("task_command", 2)
        self._weight = self.DeclareVectorInputPort("command_weight", 1)
        self._ydot = self.DeclareVectorInputPort("ydot", 2)
        self._i = hand_joint.velocity_start()
        self._v = nq + self._i
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc)

    def _calc(self, context, output):
        v = self._state.Eval(context)[self._v : self._v + 3]
        w = self._weight.Eval(context)[0]
        c = w / (w + LAMBDA)
        f = MASS * (
            c * K_V * (self._command.Eval(context) - self._ydot.Eval(context))
            - (1 - c) * D_NULL * v[:2]
        )
        tau = np.zeros(self._nv)
        tau[self._i : self._i + 3] = [f[0], f[1], -MASS * 0.01 * D_NULL * v[2]]
        output.SetFromVector(tau)


class PlanarScene:
    """Hand and object point masses, the relative coordinate, the MP and the controller."""

    def __init__(self, primitive, *, activation=1.0, hand_xy=(0.0, 0.0), object_xy=(0.5, 0.2)):
        builder = DiagramBuilder()
        plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
        plant.mutable_gravity_field().set_gravity_vector([0, 0, 0])
        inertia = SpatialInertia.SolidSphereWithMass(MASS, 0.05)
        hand = plant.AddRigidBody("hand", inertia)
        obj = plant.AddRigidBody("object", inertia)
        self.hand_joint = plant.AddJoint(
            PlanarJoint("hand_joint", plant.world_frame(), hand.body_frame())
        )
        self.object_joint = plant.AddJoint(
            PlanarJoint("object_joint", plant.world_frame(), obj.body_frame())
        )
        plant.Finalize()
        coordinate = builder.AddSystem(RelativePosition(plant, self.hand_joint, self.object_joint))
        controller = builder.AddSystem(SingleTaskController(plant, self.hand_joint))
        builder.AddSystem(primitive)
        source = builder.AddSystem(ConstantVectorSource([activation]))
        builder.Connect(plant.get_state_output_port(), coordinate.get_input_port())
        builder.Connect(plant.get_state_output_port(), controller.get_input_port(0))
        connect_task_state(
            builder,
            y=coordinate.GetOutputPort("y"),
            ydot=coordinate.GetOutputPort("ydot"),
            primitive=primitive,
        )
        builder.Connect(source.get_output_port(), primitive.get_activation_input_port())
        builder.Connect(primitive.get_task_command_output_port(), controller.get_input_port(1))
        builder.Connect(primitive.get_command_weight_output_port(), controller.get_input_port(2))
        builder.Connect(coordinate.GetOutputPort("ydot"), controller.get_input_port(3))
        builder.Connect(
            controller.get_output_port(), plant.get_applied_generalized_force_input_port()
        )
        self.logs = {}
        for name, port in [
            ("y", coordinate.GetOutputPort("y")),
            ("g", primitive.get_goal_distance_output_port()),
            ("r", primitive.get_responsibility_output_port()),
            ("p", primitive.get_prediction_error_output_port()),
            ("command", primitive.get_task_command_output_port()),
        ]:
            log = builder.AddSystem(VectorLogSink(port.size(), publish_period=0.005))
            builder.Connect(port, log.get_input_port())
            self.logs[name] = log
        self.plant = plant
        self.primitive = primitive
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.simulator.get_mutable_integrator().set_target_accuracy(1e-7)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.hand_joint.set_translation(self.plant_context, hand_xy)
        self.object_joint.set_translation(self.plant_context, object_xy)
        self.simulator.Initialize()

    def log(self, name):
        log = self.logs[name].FindLog(self.context)
        return log.sample_times(), log.data()

    def hand_xy(self):
        return self.hand_joint.get_translation(self.plant_context).copy()

    def move_object_by(self, delta):
        xy = self.object_joint.get_translation(self.plant_context)
        self.object_joint.set_translation(self.plant_context, xy + np.asarray(delta))


def reach_config(**overrides):
    kwargs = dict(
        name="reach",
        goal=[-0.1, 0.0],
        gain=2.0,
        max_speed=0.3,
        goal_range=0.6,
        prediction=PredictionConfig(time_constant=0.02, error_scale=0.02),
    )
    kwargs.update(overrides)
    return LinearAttractorConfig(**kwargs)


def reference_relative_motion(y0, goal, times, *, gain, max_speed, weight=1.0, dt=1e-4):
    """RK4 of the closed loop y' = v, v' = c K_V (sat(K (y* - y)) - v) - (1 - c) D_NULL v."""
    c = weight / (weight + LAMBDA)

    def f(x):
        y, v = x[:2], x[2:]
        u = gain * (goal - y)
        speed = np.linalg.norm(u)
        if speed > max_speed:
            u = u * max_speed / speed
        return np.concatenate([v, c * K_V * (u - v) - (1 - c) * D_NULL * v])

    x = np.concatenate([y0, np.zeros(2)])
    out, t = [], 0.0
    for t_next in times:
        while t < t_next - 1e-12:
            h = min(dt, t_next - t)
            k1 = f(x)
            k2 = f(x + h / 2 * k1)
            k3 = f(x + h / 2 * k2)
            k4 = f(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        out.append(x[:2].copy())
    return np.array(out)


def test_attractor_converges_to_goal_like_the_closed_loop_ode():
    config = reach_config()
    scene = PlanarScene(LinearAttractorPrimitive(config))
    scene.simulator.AdvanceTo(4.0)
    t, y = scene.log("y")
    expected = reference_relative_motion(
        np.array([-0.5, -0.2]), np.array(config.goal), t, gain=2.0, max_speed=0.3
    )
    np.testing.assert_allclose(y.T, expected, atol=2e-5)
    np.testing.assert_allclose(y[:, -1], config.goal, atol=1e-3)


def test_goal_distance_decreases_monotonically_to_zero_and_signals_stay_in_unit_interval():
    scene = PlanarScene(LinearAttractorPrimitive(reach_config()))
    scene.simulator.AdvanceTo(5.0)
    t, g = scene.log("g")
    _, y = scene.log("y")
    g = g[0]
    # g against its definition, from the logged y.
    np.testing.assert_allclose(
        g, np.minimum(1.0, np.linalg.norm(y.T - [-0.1, 0.0], axis=1) / 0.6), atol=1e-12
    )
    assert np.all(np.diff(g) <= 1e-12), "g must not increase"
    assert g[-1] < 1e-3
    assert g[0] > 0.7
    for name in ("g", "r", "p"):
        values = scene.log(name)[1]
        assert np.all((values >= 0.0) & (values <= 1.0)), name
    np.testing.assert_allclose(scene.log("r")[1], 1.0)
    assert np.max(scene.log("p")[1]) < 0.5  # undisturbed motion: small prediction error
    speeds = np.linalg.norm(scene.log("command")[1], axis=0)
    assert np.max(speeds) <= 0.3 + 1e-12


def test_object_displacement_raises_prediction_error_and_mp_adapts():
    config = reach_config()
    scene = PlanarScene(LinearAttractorPrimitive(config))
    scene.simulator.AdvanceTo(1.0)  # mid-motion
    p_before = scene.primitive.get_prediction_error_output_port().Eval(
        scene.primitive.GetMyContextFromRoot(scene.context)
    )[0]
    assert p_before < 0.3
    scene.move_object_by([0.05, 0.0])  # a state reset of the object, 5 cm
    t_reset = scene.context.get_time()
    scene.simulator.AdvanceTo(4.5)
    t, p = scene.log("p")
    p = p[0]
    after = t > t_reset
    within_50ms = after & (t <= t_reset + 0.05)
    assert np.max(p[within_50ms]) > 0.5
    late = t > t_reset + 1.0
    assert np.max(p[late]) < 0.1
    # The relative coordinate brings the hand to the goal relative to the moved object.
    _, y = scene.log("y")
    np.testing.assert_allclose(y[:, -1], config.goal, atol=1e-3)


def test_prediction_error_of_inactive_mp_decays_with_prediction_time_constant():
    # With a = 0 the expected velocity is the observed ydot, so after a jump Delta of y the
    # error is exactly e(t) = Delta exp(-(t - t0) / T_p), whatever the hand does.
    config = reach_config(prediction=PredictionConfig(time_constant=0.05, error_scale=0.1))
    scene = PlanarScene(LinearAttractorPrimitive(config), activation=0.0)
    scene.simulator.AdvanceTo(0.3)
    t0 = scene.context.get_time()
    scene.move_object_by([0.03, 0.04])  # |Delta| = 0.05
    mp_context = scene.primitive.GetMyContextFromRoot(scene.context)
    port = scene.primitive.get_prediction_error_output_port()
    for dt in (0.0, 0.01, 0.05, 0.1):
        scene.simulator.AdvanceTo(t0 + dt)
        expected = 0.05 * np.exp(-dt / 0.05) / 0.1
        np.testing.assert_allclose(port.Eval(mp_context)[0], expected, rtol=1e-4, atol=1e-7)


def test_activation_zero_commands_nothing():
    scene = PlanarScene(LinearAttractorPrimitive(reach_config()), activation=0.0)
    mp_context = scene.primitive.GetMyContextFromRoot(scene.context)
    command = scene.primitive.get_task_command_output_port().Eval(mp_context)
    assert np.linalg.norm(command) > 0.1  # the DS still has an opinion ...
    np.testing.assert_array_equal(
        scene.primitive.get_command_weight_output_port().Eval(mp_context), [0.0]
    )
    start = scene.hand_xy()
    scene.simulator.AdvanceTo(2.0)
    np.testing.assert_allclose(scene.hand_xy(), start, atol=1e-12)  # ... but moves nothing


def test_outputs_and_derivatives_match_their_definitions():
    config = reach_config(goal=[0.3, -0.2, 0.1], gain=3.0, max_speed=0.5, goal_range=0.8)
    mp = LinearAttractorPrimitive(config)
    context = mp.CreateDefaultContext()
    y = np.array([0.1, 0.1, 0.0])
    ydot = np.array([0.2, -0.1, 0.05])
    y_hat = np.array([0.105, 0.09, 0.01])
    mp.get_activation_input_port().FixValue(context, [0.25])
    mp.get_task_state_input_port().FixValue(context, np.concatenate([y, ydot]))
    context.SetContinuousState(y_hat)
    goal = np.array(config.goal)
    unsaturated = 3.0 * (goal - y)
    ydot_des = unsaturated * 0.5 / np.linalg.norm(unsaturated)  # |3 (y* - y)| > 0.5
    np.testing.assert_allclose(
        mp.get_task_command_output_port().Eval(context), ydot_des, rtol=1e-14
    )
    np.testing.assert_allclose(
        mp.get_goal_distance_output_port().Eval(context),
        [np.linalg.norm(goal - y) / 0.8],
        rtol=1e-14,
    )
    np.testing.assert_allclose(
        mp.get_prediction_error_output_port().Eval(context),
        [np.linalg.norm(y - y_hat) / 0.02],
        rtol=1e-14,
    )
    np.testing.assert_allclose(mp.get_y_hat_output_port().Eval(context), y_hat)
    np.testing.assert_allclose(
        mp.EvalTimeDerivatives(context).CopyToVector(),
        0.25 * ydot_des + 0.75 * ydot + (y - y_hat) / 0.02,
        rtol=1e-12,
    )
    mp.get_activation_input_port().FixValue(context, [1.7])  # clipped
    np.testing.assert_array_equal(mp.get_command_weight_output_port().Eval(context), [1.0])


def test_goal_is_a_context_parameter():
    mp = LinearAttractorPrimitive(reach_config())
    context = mp.CreateDefaultContext()
    mp.get_task_state_input_port().FixValue(context, [0.0, 0.0, 0.0, 0.0])
    mp.SetGoal(context, [0.1, 0.0])
    np.testing.assert_allclose(mp.GetGoal(context), [0.1, 0.0])
    np.testing.assert_allclose(mp.get_task_command_output_port().Eval(context), [0.2, 0.0])
    with pytest.raises(ValueError, match="goal: expected 2 finite numbers"):
        mp.SetGoal(context, [0.1, 0.0, 0.0])


def test_signals_do_not_depend_on_activation_so_feedback_loops_are_not_algebraic():
    mp = LinearAttractorPrimitive(reach_config())
    a = mp.get_activation_input_port().get_index()
    for port in (
        mp.get_goal_distance_output_port(),
        mp.get_responsibility_output_port(),
        mp.get_prediction_error_output_port(),
        mp.get_y_hat_output_port(),
        mp.get_task_command_output_port(),
    ):
        assert not mp.HasDirectFeedthrough(a, port.get_index()), port.get_name()
    assert mp.HasDirectFeedthrough(a, mp.get_command_weight_output_port().get_index())
    # Close the loop a = 1 - g (direct feedthrough in the feedback path): it must build and run.
    builder = DiagramBuilder()
    builder.AddSystem(mp)
    feedback = builder.AddSystem(AffineSystem(D=[[-1.0]], y0=[1.0]))
    task = builder.AddSystem(ConstantVectorSource([-0.4, 0.0, 0.0, 0.0]))
    builder.Connect(task.get_output_port(), mp.get_task_state_input_port())
    builder.Connect(mp.get_goal_distance_output_port(), feedback.get_input_port())
    builder.Connect(feedback.get_output_port(), mp.get_activation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.1)
    mp_context = mp.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_allclose(
        mp.get_command_weight_output_port().Eval(mp_context), [1.0 - 0.3 / 0.6]
    )


def test_gaussian_mixture_responsibility_matches_scipy_density():
    centers = [[0.6, 0.0, 0.3], [0.4, 0.4, 0.2]]
    widths = [[0.2, 0.3, 0.15], [0.1, 0.1, 0.1]]
    weights = [0.9, 0.6]
    config = reach_config(
        goal=[0.0, 0.0],
        responsibility=GaussianMixtureResponsibility(
            centers=centers, widths=widths, weights=weights
        ),
    )
    mp = LinearAttractorPrimitive(config)
    context = mp.CreateDefaultContext()
    mp.get_task_state_input_port().FixValue(context, np.zeros(4))
    rng = np.random.default_rng(7)
    for s in rng.uniform([0.2, -0.3, 0.0], [0.8, 0.6, 0.5], size=(20, 3)):
        mp.get_situation_input_port().FixValue(context, s)
        expected = 0.0
        for c, w, wk in zip(centers, widths, weights, strict=True):
            cov = np.diag(np.square(w))
            peak = multivariate_normal.pdf(c, mean=c, cov=cov)
            expected += wk * multivariate_normal.pdf(s, mean=c, cov=cov) / peak
        np.testing.assert_allclose(
            mp.get_responsibility_output_port().Eval(context), [min(1.0, expected)], rtol=1e-10
        )


def test_sigmoid_responsibility_on_task_state_matches_expit():
    config = reach_config(
        responsibility=SigmoidResponsibility(
            source="task_state", direction=[0.0, 1.0], threshold=0.05, steepness=-40.0
        )
    )
    mp = LinearAttractorPrimitive(config)
    assert mp.get_situation_input_port() is None
    context = mp.CreateDefaultContext()
    for y1 in (-1.0, 0.0, 0.05, 0.08, 1.0):
        mp.get_task_state_input_port().FixValue(context, [0.3, y1, 0.0, 0.0])
        np.testing.assert_allclose(
            mp.get_responsibility_output_port().Eval(context),
            [expit(-40.0 * (y1 - 0.05))],
            rtol=1e-12,
        )


def test_non_finite_task_state_raises_simulation_diverged():
    mp = LinearAttractorPrimitive(reach_config())
    context = mp.CreateDefaultContext()
    mp.get_activation_input_port().FixValue(context, [1.0])
    mp.get_task_state_input_port().FixValue(context, [np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(SimulationDivergedError, match="movement primitive 'reach'"):
        mp.EvalTimeDerivatives(context)


def test_configs_load_from_yaml():
    config = yaml_load_typed(
        schema=LinearAttractorConfig,
        data="""
name: pre_grasp
goal: [-0.1, 0.0, 0.05]
gain: 1.5
prediction: {time_constant: 0.03, error_scale: 0.05}
responsibility: !GaussianMixtureResponsibility
  centers: [[0.6, 0.0, 0.3]]
  widths: [[0.3, 0.3, 0.3]]
""",
    )
    assert config.goal == [-0.1, 0.0, 0.05]
    assert config.prediction.time_constant == 0.03
    assert isinstance(config.responsibility, GaussianMixtureResponsibility)
    mp = LinearAttractorPrimitive(config)
    assert mp.get_situation_input_port().size() == 3
    fingers = yaml_load_typed(schema=FingersConfig, data="goal: [1.5, 1.5, 1.5]\n")
    assert isinstance(fingers.responsibility, ConstantResponsibility)
    dmp = yaml_load_typed(
        schema=DmpConfig,
        data="goal: [1.0]\nweights: [[0.0, 1.0]]\ndemo_start: [0.0]\ndemo_goal: [1.0]\n",
    )
    dmp.validate()


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            dict(avoid=AvoidBox(center=[0.0, 0.0], half_extents=[0.09, 0.05])),
            r"goal: expected a goal at least avoid\.influence = 0\.03 outside the avoided "
            r"box \(it is 0\.01 outside\), got \[-0\.1, 0\.0\]",
        ),
        (
            dict(avoid=AvoidBox(center=[0.0, 0.0], half_extents=[0.08, 0.0])),
            r"avoid\.half_extents: expected half sizes > 0",
        ),
        (
            dict(avoid=AvoidBox(center=[0.0, 0.0, 0.0])),
            r"avoid\.center: expected a list of 2 numbers",
        ),
        (
            dict(goal_reference="latched", avoid=AvoidBox(center=[0.3, 0.0],
                                                           half_extents=[0.1, 0.1])),
            r"avoid: expected null with goal_reference 'latched'",
        ),
        (dict(goal=[]), r"LinearAttractorConfig.goal: expected a non-empty list"),
        (dict(goal=[0.0, float("nan")]), r"LinearAttractorConfig.goal: expected a non-empty"),
        (dict(gain=0.0), r"LinearAttractorConfig.gain: expected a finite number > 0"),
        (dict(max_speed=-1.0), r"LinearAttractorConfig.max_speed: expected a finite number > 0"),
        (dict(goal_range=0.0), r"LinearAttractorConfig.goal_range: expected a finite number > 0"),
        (dict(name=""), r"LinearAttractorConfig.name: expected a non-empty string"),
        (
            dict(prediction=PredictionConfig(time_constant=0.0)),
            r"LinearAttractorConfig.prediction.time_constant: expected a finite number > 0",
        ),
        (
            dict(prediction=PredictionConfig(error_scale=-0.1)),
            r"LinearAttractorConfig.prediction.error_scale: expected a finite number > 0",
        ),
        (dict(prediction={"time_constant": 0.1}), r"prediction: expected a PredictionConfig"),
        (dict(responsibility=0.5), r"responsibility: expected ConstantResponsibility"),
        (
            dict(responsibility=ConstantResponsibility(value=1.5)),
            r"responsibility.value: expected a number in \[0, 1\]",
        ),
        (
            dict(responsibility=GaussianMixtureResponsibility(centers=[], widths=[])),
            r"responsibility.centers: expected a non-empty list of lists",
        ),
        (
            dict(responsibility=GaussianMixtureResponsibility(centers=[[0, 0]], widths=[[0.1, 0]])),
            r"responsibility.widths\[0\]\[1\]: expected a finite number > 0",
        ),
        (
            dict(
                responsibility=GaussianMixtureResponsibility(
                    centers=[[0, 0]], widths=[[0.1, 0.1]], weights=[1.2]
                )
            ),
            r"responsibility.weights\[0\]: expected a number in \(0, 1\]",
        ),
        (
            dict(
                responsibility=GaussianMixtureResponsibility(
                    centers=[[0, 0], [1, 1]], widths=[[0.1, 0.1]]
                )
            ),
            r"responsibility.widths: expected 2 rows",
        ),
        (
            dict(responsibility=SigmoidResponsibility(direction=[1.0], steepness=0.0)),
            r"responsibility.steepness: expected a finite non-zero number",
        ),
        (
            dict(responsibility=SigmoidResponsibility(source="world", direction=[1.0])),
            r"responsibility.source: expected 'situation' or 'task_state'",
        ),
        (
            dict(responsibility=SigmoidResponsibility(source="task_state", direction=[1.0])),
            r"responsibility.source: expected a model of dimension 2",
        ),
    ],
)
def test_bad_attractor_config_raises_its_message(overrides, message):
    with pytest.raises(ValueError, match=message):
        LinearAttractorPrimitive(reach_config(**overrides))


def test_connect_task_state_rejects_size_mismatch():
    builder = DiagramBuilder()
    mp = builder.AddSystem(LinearAttractorPrimitive(reach_config()))
    source = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    with pytest.raises(ValueError, match="expects y and ydot of size 2, got y of size 3"):
        connect_task_state(
            builder, y=source.get_output_port(), ydot=source.get_output_port(), primitive=mp
        )


class _Ramp(LeafSystem):
    """Test source: activation 0 before t_on, 1 after; task state y = v t (so ydot = v)."""

    def __init__(self, t_on, v):
        super().__init__()
        self._t_on, self._v = t_on, np.asarray(v, float)
        self.DeclareVectorOutputPort("activation", 1, self._calc_a)
        self.DeclareVectorOutputPort("task_state", 2 * len(v), self._calc_task)

    def _calc_a(self, context, output):
        output.SetAtIndex(0, 1.0 if context.get_time() >= self._t_on else 0.0)

    def _calc_task(self, context, output):
        t = context.get_time()
        output.SetFromVector(np.concatenate([self._v * t, self._v]))


def test_latched_goal_is_an_offset_from_where_y_was_when_the_activation_rose():
    """y moves at v; the activation steps to 1 at t_on: the goal freezes at y(t_on) + offset
    (to within v T_L, the latch's lag), and before t_on it moves with y."""
    v = np.array([0.1, -0.05])
    offset = np.array([0.0, 0.18])
    T_L = 0.02
    t_on = 0.6
    config = reach_config(goal=offset.tolist(), goal_reference="latched",
                          latch_time_constant=T_L, goal_range=0.5)
    builder = DiagramBuilder()
    mp = builder.AddSystem(LinearAttractorPrimitive(config))
    source = builder.AddSystem(_Ramp(t_on, v))
    builder.Connect(source.GetOutputPort("activation"), mp.get_activation_input_port())
    builder.Connect(source.GetOutputPort("task_state"), mp.get_task_state_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    mp_context = mp.GetMyContextFromRoot(context)

    def y_L():
        return mp.get_state_output_port().Eval(mp_context)[2:]

    simulator.AdvanceTo(0.5)
    # While off, the latch follows y with the lag v T_L.
    np.testing.assert_allclose(y_L(), v * 0.5 - v * T_L, atol=1e-4)
    g_off = mp.get_goal_distance_output_port().Eval(mp_context)[0]
    np.testing.assert_allclose(g_off, np.linalg.norm(offset - v * T_L) / 0.5, atol=1e-3)
    simulator.AdvanceTo(1.5)
    latched = y_L()
    np.testing.assert_allclose(latched, v * t_on - v * T_L, atol=2e-4)
    # Frozen while on.
    simulator.AdvanceTo(2.0)
    np.testing.assert_allclose(y_L(), latched, atol=1e-12)
    y = v * 2.0
    expected = 2.0 * (latched + offset - y)  # reach_config's gain, below its speed limit.
    speed = np.linalg.norm(expected)
    if speed > config.max_speed:
        expected *= config.max_speed / speed
    np.testing.assert_allclose(
        mp.get_task_command_output_port().Eval(mp_context), expected, atol=1e-9
    )


def test_fixed_goal_has_no_latch_state():
    mp = LinearAttractorPrimitive(reach_config())
    assert mp.get_state_output_port().size() == mp.num_y


def _avoid_command(y, **avoid):
    """ydot_des of the attractor towards (-0.12, 0, 0) around a book-sized box at the origin
    (the Pre-Grasp geometry of diagrams/grasp_box.yaml), and of the same attractor without
    the box."""
    kwargs = dict(name="reach", goal=[-0.12, 0.0, 0.0], gain=5.0, max_speed=0.7,
                  goal_range=0.15)
    box = AvoidBox(center=[0.0, 0.0, 0.0], half_extents=[0.09, 0.1, 0.15], **avoid)
    with_box = LinearAttractorPrimitive(LinearAttractorConfig(**kwargs, avoid=box))
    plain = LinearAttractorPrimitive(LinearAttractorConfig(**kwargs))
    commands = []
    for mp in (with_box, plain):
        context = mp.CreateDefaultContext()
        mp.get_task_state_input_port().FixValue(context, np.concatenate([y, np.zeros(3)]))
        commands.append(mp.get_task_command_output_port().Eval(context).copy())
    return commands


def test_avoided_box_turns_the_flow_around_its_face():
    """On the box's top face the flow towards a goal in front of and below the box has no
    part into the box (it slides back along the face); within the influence the inward part
    shrinks; beyond it, and inside the box, the flow is the plain attractor's."""
    on_top, plain = _avoid_command([-0.05, 0.01, 0.15 + 1e-5])
    assert plain[2] < -0.1  # the straight line goes down through the box
    assert on_top[2] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(on_top[:2], plain[:2], rtol=1e-12)
    near, plain_near = _avoid_command([-0.05, 0.01, 0.165])
    assert plain_near[2] < near[2] < 0.0
    # Beyond the influence, in front of the box (the approach to the goal), and inside it.
    for y in ([-0.05, 0.0, 0.19], [-0.2, 0.0, 0.05], [-0.13, 0.05, 0.0], [0.0, 0.0, 0.0]):
        with_box, plain = _avoid_command(y)
        np.testing.assert_array_equal(with_box, plain)
    # At the box's front-top edge the flow descends only as fast as it moves away from it.
    edge, _ = _avoid_command([-0.09 - 1e-5, 0.0, 0.15 + 1e-5])
    assert edge[0] < 0.0 and np.dot(edge, [-1.0, 0.0, 1.0]) >= -1e-6


def test_flow_around_the_box_reaches_the_goal_without_entering_it():
    """Euler integration of ydot = ydot_des from above the box (where a hand is after an
    object slipped out of it) reaches the goal in front of the box and never enters the
    box; the plain attractor's straight line does."""
    box_low = np.array([-0.09, -0.1, -0.15])
    box_high = -box_low
    for use_box in (True, False):
        y = np.array([-0.04, 0.02, 0.17])
        entered = False
        for _ in range(4000):
            with_box, plain = _avoid_command(y)
            y = y + 1e-3 * (with_box if use_box else plain)
            entered |= bool(np.all(y > box_low) and np.all(y < box_high))
        assert entered is not use_box
        np.testing.assert_allclose(y, [-0.12, 0.0, 0.0], atol=1e-4)
