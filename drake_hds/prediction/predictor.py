"""The predictor: a receding-horizon look-ahead on its own copy of the skill hierarchy (paper
Section III-C, Eq. 11, Fig. 7).

Every ``period`` the :class:`Predictor` copies the live plant state and the live hierarchy's
state vector into its own Diagram (a copy of the hierarchy, built by the same
:func:`~drake_hds.skills.BuildSkillHierarchyDiagram` from the same spec, driving a robot
model), advances that copy over the ``horizon`` "as in regular control cycles", accumulates
the predicted collision and joint-limit costs into C in [0, 1], and holds C until the next
update. C inhibits the skills through the competitive activation dynamics' ``predicted_cost``
input (Eq. 10-11).

Long because the :class:`Lookahead` (the copied hierarchy, its robot model and simulator)
and the :class:`Predictor` system that owns it share one state-copy layout and config, and
the look-ahead has no user but the predictor.
"""


import copy
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    ContactResults,
    ExternallyAppliedSpatialForce,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
)
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from drake_hds.control import TaskSpaceControllerConfig
from drake_hds.coordination import BehaviourTreeConfig
from drake_hds.errors import InputError, SimulationDivergedError
from drake_hds.instrument import callback
from drake_hds.prediction.cost import MotionBound, PredictionCost, StepCost
from drake_hds.prediction.robot_model import KinematicRobot, acceleration_limits
from drake_hds.robot import RobotScene, add_robot_scene
from drake_hds.skills.build import (
    BuildSkillHierarchyDiagram,
    SkillHierarchyDiagram,
    controller_config_of,
    grasped_bodies,
    hand_couplings,
)
from drake_hds.skills.spec import SkillSpec

#: The robot models of the look-ahead; see PredictorConfig.robot_model.
ROBOT_MODELS: tuple[str, ...] = ("kinematic", "dynamic")


#: How far beyond the collision margin a look-ahead's distance query looks [m]: the gap that
#: lets the steps after it skip their query while the robot cannot have closed it
#: (:meth:`Lookahead._cost_of`). At the hand's 0.5 m/s, 5 cm are five 20 ms steps.
QUERY_CLEARANCE: float = 0.05


@dataclass
class PredictorConfig:
    """Settings of the look-ahead.

    Attributes:
        enabled: whether the scenario has a predictor (without one, C = 0).
        period: how often a prediction starts [s] (C is held in between); in a scenario, a
            whole number of plant steps.
        horizon: how far each prediction looks ahead [s]; at least ``period``.
        step: the prediction's own step [s]: the step of the copy's MP and AD states (an
            exponential-Euler step, each linear decay exact: the MPs' 20 ms latches and
            50 ms predictions, the neurons' leaks, the cost inhibition's 10 ms rise), of the
            kinematic model's joint states and of the dynamic model's plant. 10 ms: with
            20 ms steps the look-ahead of an upright pose of ``benchmarks/bench_workspace.py``
            (x 0.78, y -0.36, yaw +18 deg) drove J2 into its limit, 1 s ahead from 1.1 s on,
            while the motion itself kept it 0.13 rad inside, and the false cost switched
            Frontal off; with 10 ms (and 5 ms) that prediction keeps J2 off the limit too.
            It costs 1.8 times the look-ahead's time (296 against 163 ms per second of
            horizon, ``drake-hds bench``).
        robot_model: ``"kinematic"`` (default): the controller's commanded accelerations are
            integrated (:class:`KinematicRobot`), without contact, the scene's geometry there
            for the distance queries; ``"dynamic"``: the scene's MultibodyPlant at ``step``,
            driven by the copy's torques, with the grasped object's contact filtered and the
            free objects held against gravity.
        collision_margin: m [m] of the collision term: the cost grows from 0 at this signed
            distance between the robot and the environment to 1 at contact.
        joint_limit_margin: m_l [rad] of the joint-limit term: the cost grows from 0 at this
            distance inside an arm joint's limit to 1 at the limit. The controller's
            null-space barrier keeps the joints at least about 0.05 rad inside their limits
            (its zone is 0.3 rad wide), and the undisturbed grasp comes within 0.045 rad (J2
            while lifting): a joint predicted within 0.03 rad of a limit is one a task drives
            into it, against the barrier.
        saturation_time: T_C [s]: the predicted time at full cost that makes C = 1 (see
            :class:`Predictor`).
        stop_when_saturated: end a look-ahead once C has reached 1 (the rest of the horizon
            cannot change it); its ``first_collision_time`` then covers the steps simulated.
        prune_distance_queries: with the kinematic model, skip the distance query of a step
            at which no robot-environment pair can be within ``collision_margin`` (the bound
            of :class:`~drake_hds.prediction.cost.MotionBound` on the robot's motion since
            the last query); the costs are those of a query at every step.
        support_models: the scene's model instances that the hand may touch at no cost: the
            table the object is taken from (a flat book is grasped with the fingertips on
            the table top, and Slide-and-Grasp slides it along). The arm touching them is a
            collision, as is anything touching other models.
    """

    enabled: bool = True
    period: float = 0.1
    horizon: float = 1.0
    step: float = 0.01
    robot_model: str = "kinematic"
    collision_margin: float = 0.03
    joint_limit_margin: float = 0.03
    saturation_time: float = 0.1
    stop_when_saturated: bool = True
    prune_distance_queries: bool = True
    support_models: list[str] = dataclasses.field(default_factory=lambda: ["table"])

    def validate(self) -> None:
        """Raises ValueError naming the first field that is not as documented."""

        def fail(key: str, expected: str, got) -> None:
            raise ValueError(f"PredictorConfig.{key}: expected {expected}, got {got!r}")

        for key in ("period", "horizon", "step", "collision_margin", "joint_limit_margin",
                    "saturation_time"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value > 0
            ):
                fail(key, "a finite number > 0", value)
        if self.horizon < self.period:
            fail("horizon", f"at least the period ({self.period:g} s)", self.horizon)
        if self.step > self.horizon:
            fail("step", f"at most the horizon ({self.horizon:g} s)", self.step)
        for key in ("stop_when_saturated", "prune_distance_queries"):
            if not isinstance(getattr(self, key), bool):
                fail(key, "true or false", getattr(self, key))
        if self.robot_model not in ROBOT_MODELS:
            fail("robot_model", f"one of {list(ROBOT_MODELS)}", self.robot_model)
        if not isinstance(self.support_models, list) or not all(
            isinstance(name, str) and name for name in self.support_models
        ):
            fail("support_models", "a list of model instance names", self.support_models)


@dataclass
class Prediction:
    """One look-ahead.

    Attributes:
        cost: C in [0, 1].
        first_collision_time: the time into the horizon [s] of the first predicted state in
            contact with the environment (collision term 1) when the present is not, or inf.
        times: (N,) the predicted steps' times into the horizon [s].
        step_costs: (N,) each step's cost, max(collision, joint limit) (the present's is
            subtracted only in ``cost``).
        min_distances: (N,) each step's smallest robot-environment distance within the
            margin [m] (inf beyond it).
        plant_states: (N, nq + nv) the predicted plant states, when recorded, else None.
    """

    cost: float
    first_collision_time: float
    times: np.ndarray
    step_costs: np.ndarray
    min_distances: np.ndarray
    plant_states: np.ndarray | None = None


class Lookahead:
    """The predictor's own Diagram, Context and Simulator: a copy of the hierarchy and a
    robot model, and the cost of what they predict.

    The copy is built by :func:`~drake_hds.skills.BuildSkillHierarchyDiagram` from ``spec``
    (the call that builds the live hierarchy), on a scene of its own built from the same
    ``scene`` file, with the same ``coordinator`` (and ``behaviour_tree`` settings), its MPs
    and ADs stepping at ``config.step``; it has no predictor inside. Its ``predicted_cost``
    input is 0: the copy predicts the current action flow as it would go on, unaltered by the
    cost it is there to estimate (fed its own C, a predicted collision would stop the
    predicted motion, and C would oscillate between predictions). Cost inhibition already in
    the copied AD states decays in the copy as it does live. The root activation and the
    contact results (the grasp force the Fingers-Close primitives sense) are held at their
    live values over the horizon. Every system of the copy is discrete, so the look-ahead's
    Simulator only steps events; it initialises without initialisation events (the copied
    states are the start).
    """

    def __init__(
        self,
        spec: SkillSpec,
        scene: str,
        *,
        plant_config: MultibodyPlantConfig,
        controller_config: TaskSpaceControllerConfig,
        config: PredictorConfig,
        coordinator: str = "activation_dynamics",
        behaviour_tree: BehaviourTreeConfig | None = None,
    ):
        config.validate()
        self.config = config
        step = float(config.step)
        controller_config = prediction_controller_config(spec, controller_config, step)
        builder = DiagramBuilder()
        if config.robot_model == "kinematic":
            model_builder = DiagramBuilder()
            robot_scene = add_robot_scene(model_builder, scene=scene, plant_config=plant_config)
            self._model_diagram = model_builder.Build()
            self._model_diagram.set_name("prediction_robot_model")
            self._model_context = self._model_diagram.CreateDefaultContext()
            hierarchy = BuildSkillHierarchyDiagram(
                spec, robot_scene, time_step=step, controller_config=controller_config,
                logging_outputs=False, name="skill_hierarchy_copy", coordinator=coordinator,
                behaviour_tree=behaviour_tree, next_task_rates=True,
            )
            sub = builder.AddSystem(hierarchy.diagram)
            plant = robot_scene.plant
            plant_context = plant.GetMyContextFromRoot(self._model_context)
            hand = robot_scene.hand_actuated_joints
            robot = builder.AddSystem(KinematicRobot(
                plant, arm_joints=robot_scene.arm_joints, hand_joints=hand,
                couplings=hand_couplings(robot_scene),
                acceleration_limits=acceleration_limits(
                    plant, plant_context, [*robot_scene.arm_joints, *hand],
                    [None] * len(robot_scene.arm_joints)
                    + [controller_config.hand_joint_inertia] * len(hand),
                ),
                time_step=step,
            ))
            builder.Connect(sub.GetOutputPort("acceleration"), robot.get_acceleration_input_port())
            builder.Connect(robot.get_plant_state_output_port(), sub.GetInputPort("plant_state"))
            builder.Connect(robot.get_generalized_acceleration_output_port(),
                            sub.GetInputPort("generalized_acceleration"))
            self._robot = robot
        else:
            prediction_plant_config = copy.copy(plant_config)
            prediction_plant_config.time_step = step
            robot_scene = add_robot_scene(
                builder, scene=scene, plant_config=prediction_plant_config
            )
            self._model_diagram = None
            # The hand's virtual inertia is given for a 1 ms step (see the scenario's
            # controller): scaled to the prediction's plant step.
            scaled = dataclasses.replace(
                controller_config,
                hand_joint_inertia=controller_config.hand_joint_inertia * 1e-3 / step,
            )
            hierarchy = BuildSkillHierarchyDiagram(
                spec, robot_scene, time_step=step, controller_config=scaled,
                logging_outputs=False, name="skill_hierarchy_copy", coordinator=coordinator,
                behaviour_tree=behaviour_tree,
            )
            sub = builder.AddSystem(hierarchy.diagram)
            plant = robot_scene.plant
            builder.Connect(plant.get_state_output_port(), sub.GetInputPort("plant_state"))
            if sub.HasInputPort("generalized_acceleration"):
                builder.Connect(plant.get_generalized_acceleration_output_port(),
                                sub.GetInputPort("generalized_acceleration"))
            builder.Connect(sub.GetOutputPort("actuation"), plant.get_actuation_input_port())
            hold = builder.AddNamedSystem("hold_environment", ConstantValueSource(
                AbstractValue.Make(_gravity_compensation(robot_scene))
            ))
            builder.Connect(hold.get_output_port(), plant.get_applied_spatial_force_input_port())
            self._robot = None
        no_cost = builder.AddNamedSystem("no_predicted_cost", ConstantVectorSource(np.zeros(1)))
        builder.Connect(no_cost.get_output_port(), sub.GetInputPort("predicted_cost"))
        builder.ExportInput(sub.GetInputPort("root_activation"), "root_activation")
        if sub.HasInputPort("contact_results"):
            builder.ExportInput(sub.GetInputPort("contact_results"), "contact_results")
        self.diagram = builder.Build()
        self.diagram.set_name("lookahead")
        self._root_input = self.diagram.GetInputPort("root_activation")
        self._contact_input = (
            self.diagram.GetInputPort("contact_results")
            if self.diagram.HasInputPort("contact_results") else None
        )
        self.hierarchy: SkillHierarchyDiagram = hierarchy
        self.scene: RobotScene = robot_scene
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self._initialize = InitializeParams(suppress_initialization_events=True)
        plant = robot_scene.plant
        supports = []
        for name in config.support_models:
            if not plant.HasModelInstanceNamed(name):
                raise InputError(
                    f"predictor.support_models: expected model instances of the scene "
                    f"{scene!r}, got {name!r}"
                )
            supports.append((robot_scene.hand, plant.GetModelInstanceByName(name)))
        self.cost = PredictionCost(
            robot_scene.plant, robot_scene.scene_graph,
            robot_models=[robot_scene.arm, robot_scene.hand],
            grasped_bodies=grasped_bodies(spec, plant).values(),
            limit_joints=robot_scene.arm_joints, collision_margin=config.collision_margin,
            joint_limit_margin=config.joint_limit_margin, allowed_contacts=supports,
        )
        self.cost.ApplyFilters(self._scene_graph_context())
        self._motion_bound = (
            MotionBound.Make(plant, robot_scene.scene_graph, [robot_scene.arm, robot_scene.hand])
            if self._robot is not None and config.prune_distance_queries else None)
        self._last_query = None
        # The velocities that are not the robot's: the dynamic model starts them at rest.
        robot_v = np.zeros(plant.num_velocities(), dtype=bool)
        for joint in [*robot_scene.arm_joints, *robot_scene.hand_actuated_joints,
                      *robot_scene.hand_coupled_joints]:
            robot_v[joint.velocity_start()] = True
        self._environment_v = ~robot_v
        self.num_steps = max(1, int(round(config.horizon / step)))
        self.step = step

    def _scene_graph_context(self) -> Context:
        root = self._model_context if self._model_diagram is not None else self.context
        return self.scene.scene_graph.GetMyMutableContextFromRoot(root)

    def _plant_context(self) -> Context:
        root = self._model_context if self._model_diagram is not None else self.context
        return self.scene.plant.GetMyMutableContextFromRoot(root)

    def _predicted_plant_state(self) -> np.ndarray:
        if self._robot is not None:
            return self._robot.get_plant_state_output_port().Eval(
                self._robot.GetMyContextFromRoot(self.context))
        return self.scene.plant.get_state_output_port().Eval(
            self.scene.plant.GetMyContextFromRoot(self.context))

    def _cost_of(self, x: np.ndarray, *, first: bool = False) -> StepCost:
        """The cost of the predicted plant state ``x`` (the kinematic model's geometry is
        posed from it first; the dynamic model's plant already holds it).

        The distance query looks QUERY_CLEARANCE beyond the collision margin; until the
        robot's geometry may have moved (:class:`MotionBound`) by more than the gap between
        the nearest distance found there and the margin, no pair can be within the margin,
        and the steps that follow are costed without a query (or posing the geometry). The
        environment stands still in the kinematic model; the dynamic model queries every
        step. ``first`` starts a look-ahead: always a query."""
        q = x[: self.scene.plant.num_positions()]
        bound = self._motion_bound
        if bound is not None and not first:
            q0, nearest = self._last_query
            if nearest - bound(q, q0) > self.cost.collision_margin:
                return self.cost.EvaluateFree(q)
        if self._robot is not None:
            self.scene.plant.SetPositions(self._plant_context(), q)
        cost = self.cost.Evaluate(
            self.scene.scene_graph.get_query_output_port().Eval(self._scene_graph_context()),
            q, clearance=QUERY_CLEARANCE if bound is not None else 0.0)
        if bound is not None:
            self._last_query = (q.copy(), min(cost.nearest,
                                              self.cost.collision_margin + QUERY_CLEARANCE))
        return cost

    def Predict(
        self,
        plant_state: np.ndarray,
        hierarchy_state: np.ndarray,
        root_activation: float,
        contact_results: ContactResults | None = None,
        *,
        record: bool = False,
    ) -> Prediction:
        """Runs one look-ahead from the given live values.

        C = min(1, (1 / T_C) sum_k max(0, c_k - c_0) h): the cost c_k = max(collision,
        joint limit) of each predicted step k = 1..N (h = ``step``, N h = ``horizon``) in
        excess of the present state's c_0, integrated over the horizon with equal weight and
        saturated at T_C = ``saturation_time``; with ``stop_when_saturated`` the look-ahead
        ends at the step where C reaches 1 (the steps not simulated are NaN in ``times``,
        ``step_costs`` and ``min_distances``).

        - A collision predicted anywhere in the horizon counts in full once the robot is
          predicted to stay in it for T_C; a graze of a few steps counts little; approaching
          within the margin without touching counts in proportion.
        - Equal weights, since the horizon (1 s) is about the time a skill switch takes to
          take effect: a collision 0.9 s ahead is as much a reason to switch now as one
          0.3 s ahead.
        - Only the excess over the present counts: C is what the current action flow is
          about to add. A cost the robot already has (a joint at its limit now, a contact
          now) is not a prediction, no skill switch can undo it at once, and counting it
          would inhibit the skill that takes over as much as the one that caused it (with a
          joint at its limit during a fall of the book, the rising Slide-and-Grasp was held
          back by 0.1 s).

        Raises:
            SimulationDivergedError: the copy diverged; the message says how far into the
                horizon and in which system.
        """
        context, h = self.context, self.step
        context.SetTime(0.0)
        x = np.asarray(plant_state, dtype=float)
        if self._robot is not None:
            self._robot.SetFromPlantState(self._robot.GetMyMutableContextFromRoot(context), x)
        else:
            plant = self.scene.plant
            pc = plant.GetMyMutableContextFromRoot(context)
            v = x[plant.num_positions():].copy()
            v[self._environment_v] = 0.0  # the perceived environment stands still
            plant.SetPositionsAndVelocities(pc, np.concatenate([x[: plant.num_positions()], v]))
        self._root_input.FixValue(context, [float(root_activation)])
        if self._contact_input is not None:
            self._contact_input.FixValue(
                context, contact_results if contact_results is not None else ContactResults()
            )
        # The held outputs too, from these states and inputs.
        self.hierarchy.SetStateVector(context, hierarchy_state)
        N = self.num_steps
        times = h * np.arange(1, N + 1)
        costs, distances = np.full(N, np.nan), np.full(N, np.nan)
        states = [] if record else None
        first = math.inf
        saturation = self.config.saturation_time / h  # sum of excesses at which C = 1
        excess = 0.0
        try:
            self.simulator.Initialize(self._initialize)
            present = self._cost_of(self._predicted_plant_state(), first=True)
            for k in range(N):
                self.simulator.AdvanceTo(times[k])
                x_k = self._predicted_plant_state()
                if not np.all(np.isfinite(x_k)):
                    raise SimulationDivergedError("the predicted plant state is not finite")
                step_cost = self._cost_of(x_k)
                costs[k] = step_cost.total
                distances[k] = step_cost.min_distance
                if step_cost.collision >= 1.0 > present.collision and first == math.inf:
                    first = float(times[k])
                if states is not None:
                    states.append(x_k.copy())
                excess += max(step_cost.total - present.total, 0.0)
                if self.config.stop_when_saturated and excess >= saturation:
                    break
        except (RuntimeError, SimulationDivergedError) as e:
            text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise SimulationDivergedError(
                f"the look-ahead diverged {context.get_time():.3f} s into its horizon: {text}"
            ) from None
        done = np.isfinite(costs)
        times = np.where(done, times, np.nan)
        cost = min(1.0, float(np.maximum(costs[done] - present.total, 0.0).sum() * h
                               / self.config.saturation_time))
        return Prediction(
            cost=cost, first_collision_time=first, times=times, step_costs=costs,
            min_distances=distances,
            plant_states=np.array(states) if states is not None else None,
        )


def prediction_controller_config(
    spec: SkillSpec, controller_config: TaskSpaceControllerConfig, step: float
) -> TaskSpaceControllerConfig:
    """The copy's controller config: the live one's (with the spec's task gains), every task
    gain k replaced by k_h = (1 - exp(-k h)) / h for the prediction's step h = ``step``.

    A task's velocity loop a_y = -k (ydot - ydot_des) has the time constant 1 / k. One
    explicit step of it with k_h moves ydot by (1 - exp(-k h)) of the gap, as the loop does
    over h (an exponential step, exact for a ydot_des held over the step): k_h is about k
    for k h << 1 and at most 1 / h, so the stiff loops (Lift's k = 600 1/s, 1.7 ms) settle
    within one step instead of diverging. The live controller keeps its gains.
    """
    config = controller_config_of(spec, controller_config)

    def stepped(k: float) -> float:
        return -math.expm1(-k * step) / step

    return dataclasses.replace(
        config,
        task_gain=stepped(config.task_gain),
        task_gains={name: stepped(k) for name, k in config.task_gains.items()},
    )


def _gravity_compensation(scene: RobotScene) -> list[ExternallyAppliedSpatialForce]:
    """Forces that hold every free body outside the robot against gravity (the dynamic
    model's environment stands still, as the kinematic model's does)."""
    plant = scene.plant
    g_W = plant.gravity_field().gravity_vector()
    forces = []
    robot = {int(scene.arm), int(scene.hand)}
    for index in plant.GetFloatingBaseBodies():
        body = plant.get_body(index)
        if int(body.model_instance()) in robot:
            continue
        force = ExternallyAppliedSpatialForce()
        force.body_index = body.index()
        force.p_BoBq_B = body.default_com()
        force.F_Bq_W = SpatialForce(np.zeros(3), -body.default_mass() * g_W)
        forces.append(force)
    return forces


class Predictor(LeafSystem):
    """Receding-horizon prediction of the cost C of the current action flow (paper Eq. 11).

    .. pydrake_system::

        name: Predictor
        input_ports:
        - plant_state
        - hierarchy_state
        - root_activation
        - contact_results
        output_ports:
        - predicted_cost
        - first_collision_time

    - ``plant_state`` (nq + nv): the live plant's state.
    - ``hierarchy_state``: the live hierarchy's ``state`` output (every MP and AD state).
    - ``root_activation`` (1): the live root activation.
    - ``contact_results``: the live plant's contact results (the sensed grasp force).
    - ``predicted_cost`` (1): C in [0, 1], held between updates.
    - ``first_collision_time`` (1): the time into the horizon [s] of the first predicted
      contact with the environment at the last update, or inf.

    A periodic discrete update (``period``, from t = 0) runs one :meth:`Lookahead.Predict`
    on the system's own :class:`Lookahead` and stores [C, first collision time] in the
    discrete state (initially [0, inf]; a third entry counts the plant steps to the next
    look-ahead, see ``time_step``); both outputs depend on that state only, so the
    predictor adds no algebraic loop. It never reads another system's context and never
    advances the live one: the live values come in through its input ports, and the copy
    runs in the look-ahead's own context.

    **One C for all competing skills.** Eq. 11 already attributes C: each neuron's
    inhibition c_i follows f(u_i) C, so the skill that is active when the cost is predicted
    takes the inhibition, and the skills that are off take none. The competitive dynamics
    keep one skill dominant, and the look-ahead predicts the flow that the live activations
    set in motion, so the one C is the cost of that skill. A C per competing skill would
    need one look-ahead per skill with that skill forced on: as many times the cost, for an
    answer the paper's mechanism does not need (a skill that was inhibited comes back only
    once its c_i has decayed, and then the next prediction covers it).

    The predictor counts its updates and their wall time (:attr:`num_predictions`,
    :attr:`prediction_wall_time`) for ``drake-hds bench``.
    """

    def __init__(self, lookahead: Lookahead, *, time_step: float | None = None):
        """
        Args:
            lookahead: the look-ahead it runs.
            time_step: the live plant's step [s], or None. Given, the update is declared at
                the plant's own period and runs a look-ahead every ``period / time_step``-th
                plant step (the period must be a whole number of them): its events then fall
                on the plant's, not a rounding error apart from them (``0.1 * 3`` and
                ``0.001 * 300`` differ in the last bit), which would add a step of a few
                1e-17 s in which the plant's update and the predictor's are ordered by
                rounding.

        Raises:
            ValueError: the period is not a whole number of time steps.
        """
        super().__init__()
        self.set_name("predictor")
        self._lookahead = lookahead
        period = lookahead.config.period
        if time_step is None:
            self._every, tick = 1, period
        else:
            steps = period / time_step
            if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
                raise ValueError(
                    f"Predictor: the period ({period:g} s) is not a whole number of time "
                    f"steps ({time_step:g} s)"
                )
            self._every, tick = int(round(steps)), time_step
        plant = lookahead.scene.plant
        nx = plant.num_positions() + plant.num_velocities()
        self._plant_state = self.DeclareVectorInputPort("plant_state", nx)
        self._hierarchy_state = self.DeclareVectorInputPort(
            "hierarchy_state", lookahead.hierarchy.num_states
        )
        self._root_activation = self.DeclareVectorInputPort("root_activation", 1)
        self._contact_results = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        # [C, first collision time, ticks until the next look-ahead].
        self._state = self.DeclareDiscreteState(BasicVector([0.0, math.inf, 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=tick, offset_sec=0.0, update=callback(self, "update", self._update)
        )
        self._predicted_cost = self.DeclareVectorOutputPort(
            "predicted_cost", 1,
            lambda context, output: output.SetFromVector(
                context.get_discrete_state(self._state).value()[:1]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self._first_collision = self.DeclareVectorOutputPort(
            "first_collision_time", 1,
            lambda context, output: output.SetFromVector(
                context.get_discrete_state(self._state).value()[1:2]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.num_predictions = 0
        self.prediction_wall_time = 0.0

    @property
    def lookahead(self) -> Lookahead:
        return self._lookahead

    def get_plant_state_input_port(self):
        return self._plant_state

    def get_hierarchy_state_input_port(self):
        return self._hierarchy_state

    def get_root_activation_input_port(self):
        return self._root_activation

    def get_contact_results_input_port(self):
        return self._contact_results

    def get_predicted_cost_output_port(self):
        return self._predicted_cost

    def get_first_collision_time_output_port(self):
        return self._first_collision

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        state = context.get_discrete_state(self._state).value()
        if state[2] > 0:
            discrete_state.get_mutable_vector(self._state).SetFromVector(
                [state[0], state[1], state[2] - 1.0])
            return
        start = time.perf_counter()
        try:
            prediction = self._lookahead.Predict(
                self._plant_state.Eval(context),
                self._hierarchy_state.Eval(context),
                float(self._root_activation.Eval(context)[0]),
                self._contact_results.Eval(context),
            )
        except SimulationDivergedError as e:
            raise SimulationDivergedError(
                f"t = {context.get_time():.4f} s, system '{self.get_name()}': {e}"
            ) from None
        self.prediction_wall_time += time.perf_counter() - start
        self.num_predictions += 1
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            [prediction.cost, prediction.first_collision_time, self._every - 1.0]
        )


def AddPredictor(
    builder: DiagramBuilder,
    *,
    spec: SkillSpec,
    scene: RobotScene,
    scene_name: str,
    plant_config: MultibodyPlantConfig,
    controller_config: TaskSpaceControllerConfig,
    config: PredictorConfig,
    hierarchy: SkillHierarchyDiagram,
    root_activation,
    time_step: float | None = None,
) -> Predictor:
    """Adds a :class:`Predictor` for the live hierarchy ``hierarchy`` (its sub-Diagram already
    in ``builder``) and wires it: the live plant's state and contact results, the hierarchy's
    ``state`` and ``root_activation`` (the output port ``root_activation``) in; C out to the
    ``predicted_cost`` of every activation dynamics with w_c != 0 (0 to the others: their
    w_c c_i term is 0 anyway, and their c_i stays 0), or, for a behaviour-tree coordinator,
    to the root's entry, which the tree reads.

    The look-ahead's copy is built from ``spec`` and ``scene_name`` (the file the live scene
    came from) with the same plant and controller configs and the same coordinator as the
    live hierarchy.
    ``time_step``: see :class:`Predictor`.
    """
    lookahead = Lookahead(
        spec, scene_name, plant_config=plant_config, controller_config=controller_config,
        config=config, coordinator=hierarchy.coordinator,
        behaviour_tree=hierarchy.tree.config if hierarchy.tree is not None else None,
    )
    if lookahead.hierarchy.StateLayout() != hierarchy.StateLayout():
        raise ValueError("AddPredictor: the copy's state layout differs from the live one's")
    predictor = builder.AddSystem(Predictor(lookahead, time_step=time_step))
    plant = scene.plant
    sub = hierarchy.diagram
    builder.Connect(plant.get_state_output_port(), predictor.get_plant_state_input_port())
    builder.Connect(plant.get_contact_results_output_port(),
                    predictor.get_contact_results_input_port())
    builder.Connect(sub.GetOutputPort("state"), predictor.get_hierarchy_state_input_port())
    builder.Connect(root_activation, predictor.get_root_activation_input_port())
    builder.Connect(predictor.get_predicted_cost_output_port(),
                    sub.GetInputPort("predicted_cost"))
    return predictor


__all__ = [
    "AddPredictor",
    "Lookahead",
    "Prediction",
    "Predictor",
    "PredictorConfig",
    "ROBOT_MODELS",
]
