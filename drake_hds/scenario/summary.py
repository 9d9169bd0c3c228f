"""What a finished run says: its logged signals as arrays (:func:`collect_signals`) and
its ``summary.json`` (:func:`summarize`), with the measurements that both and the run's stop
rule read (the object's height, the fingers touching it, the completed skill, the distance
to obstacles).
"""

import numpy as np
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex, RigidBody

from drake_hds.errors import SimulationDivergedError
from drake_hds.outputs import metrics
from drake_hds.outputs.metrics import CONTACT_FORCE, SUCCESS_FINGERS, SUCCESS_HEIGHT
from drake_hds.prediction import PredictionCost
from drake_hds.primitives.laws import Responsibility
from drake_hds.primitives.task_coordinates import HeightAboveTable
from drake_hds.robot import RobotScene, hand_contact_forces
from drake_hds.scenario.build import ScenarioDiagram
from drake_hds.skills.build import hull_points


def object_height(scene: RobotScene, body: RigidBody) -> HeightAboveTable:
    """An object's lowest point above the table top (of its hull points,
    :func:`~drake_hds.skills.build.hull_points`), as a task coordinate."""
    plant = scene.plant
    return HeightAboveTable(
        plant, name=f"{body.name()}_height", body=body,
        table_top_height=scene.table_top_height,
        p_BQ_B=hull_points(scene.scene_graph, plant, body),
    )


def collect_signals(built: ScenarioDiagram, context) -> dict[str, np.ndarray]:
    """Every logged signal as arrays against time ``t``, plus the target object's pose and
    height.

    Keys: ``t``; ``<skill>.<port>`` (N, K) for every activation dynamics port logged
    (``stimulus_terms`` as (6, N, K)); ``<name>.g/.r/.p/.activation`` (K,) for every MP and
    skill; ``object.pose`` (7, K) the target object's quaternion wxyz and position;
    ``object.height`` (K,) its lowest point above the table; ``hand.velocity`` (3, K) the
    grasp centre's velocity in the world;
    ``plant.state`` (nx, K) the plant's state [q; v] (every model instance, in the plant's
    order); ``actuation`` (11, M) the plant's net actuation at every plant step, at times
    ``actuation.t`` (M,); with a predictor, ``predicted_cost`` (K,) C and
    ``predicted_first_collision_time`` (K,) [s into the horizon, inf: none]; in a scene with
    obstacles, ``obstacle.distance`` (K,) (:func:`obstacle_distances`).
    """
    signals: dict[str, np.ndarray] = {}
    state_log = built.logs["plant.state"].FindLog(context)
    t = state_log.sample_times()
    signals["t"] = t
    for key, sink in built.logs.items():
        if key == "plant.state":
            continue
        if key == "actuation":  # sampled at every plant step, on its own times
            actuation_log = sink.FindLog(context)
            signals["actuation.t"] = actuation_log.sample_times()
            signals["actuation"] = actuation_log.data()
            continue
        data = sink.FindLog(context).data()[:, : len(t)]
        if key.endswith(".signals"):
            name = key.removesuffix(".signals")
            signals[f"{name}.g"], signals[f"{name}.r"], signals[f"{name}.p"] = data
            continue
        if key.endswith(".stimulus_terms"):
            data = data.reshape(6, -1, data.shape[-1])
        elif data.shape[0] == 1 and not key.endswith((".child_activation", ".potential",
                                                      ".stimulus", ".cost_inhibition")):
            data = data[0]
        signals[key] = data
    scene = built.scene
    plant = scene.plant
    x = state_log.data()
    signals["plant.state"] = x
    start = built.target.floating_positions_start()
    signals["object.pose"] = x[start : start + 7]
    height = object_height(scene, built.target)
    work = plant.CreateDefaultContext()
    nq = plant.num_positions()
    heights = np.empty(len(t))
    for k in range(len(t)):
        plant.SetPositions(work, x[:nq, k])
        heights[k] = height.CalcY(plant, work)[0]
    signals["object.height"] = heights
    signals["hand.velocity"] = _hand_velocities(scene, x)
    distance = obstacle_distances(built, x[:nq])
    if distance is not None:
        signals["obstacle.distance"] = distance
    return signals


def _hand_velocities(scene: RobotScene, x: np.ndarray) -> np.ndarray:
    """v_WH (3, K): the grasp centre's velocity in the world at each logged state."""
    plant = scene.plant
    work = plant.CreateDefaultContext()
    velocities = np.empty((3, x.shape[1]))
    for k in range(x.shape[1]):
        plant.SetPositionsAndVelocities(work, x[:, k])
        velocities[:, k] = scene.hand_frame.CalcSpatialVelocityInWorld(work).translational()
    return velocities


def _arm_torque_rows(scene: RobotScene) -> list[int]:
    """The rows of the plant's actuation vector that drive the arm's joints."""
    plant = scene.plant
    arm = {int(j.index()) for j in scene.arm_joints}
    return [plant.get_joint_actuator(i).input_start() for i in plant.GetJointActuatorIndices()
            if int(plant.get_joint_actuator(i).joint().index()) in arm]


#: The predicted cost C above which the summary's ``predicted_cost_rise_time`` counts it as
#: risen.
PREDICTED_COST_RISE = 0.5


#: Model instances whose name starts with this are obstacles (see obstacle_distances).
OBSTACLE_PREFIX = "obstacle"


def obstacle_distances(built: ScenarioDiagram, q: np.ndarray) -> np.ndarray | None:
    """The smallest signed distance [m] between any robot geometry and any obstacle (a model
    instance named ``obstacle*``) at each of the configurations ``q`` (nq, K), from the
    scene's own geometry; None if the scene has no obstacle. <= 0: touching."""
    scene = built.scene
    plant = scene.plant
    obstacles = {
        i for i in range(plant.num_model_instances())
        if plant.GetModelInstanceName(ModelInstanceIndex(i)).startswith(OBSTACLE_PREFIX)
    }
    if not obstacles:
        return None
    robot = {int(scene.arm), int(scene.hand)}
    bodies = [plant.get_body(BodyIndex(b)) for b in range(plant.num_bodies())]
    others = [b for b in bodies if int(b.model_instance()) not in robot | obstacles]
    far = 10.0
    cost = PredictionCost(
        plant, scene.scene_graph, robot_models=[scene.arm, scene.hand], grasped_bodies=others,
        limit_joints=[], collision_margin=far, joint_limit_margin=1.0,
    )
    context = built.diagram.CreateDefaultContext()
    cost.ApplyFilters(scene.scene_graph.GetMyMutableContextFromRoot(context))
    plant_context = plant.GetMyMutableContextFromRoot(context)
    query = scene.scene_graph.get_query_output_port()
    sg_context = scene.scene_graph.GetMyContextFromRoot(context)
    distances = np.empty(q.shape[1])
    for k in range(q.shape[1]):
        plant.SetPositions(plant_context, q[:, k])
        distances[k] = cost.Evaluate(query.Eval(sg_context), q[:, k]).min_distance
    return distances


def fingers_touching(scene: RobotScene, plant_context, body: RigidBody) -> list[str]:
    """The fingers (1, 2, 3) whose links push on ``body`` with at least CONTACT_FORCE."""
    fingers = set()
    for link, f in hand_contact_forces(scene, plant_context, body).items():
        if "finger" in link and np.linalg.norm(f) >= CONTACT_FORCE:
            fingers.add(link.split("finger")[1][0])
    return sorted(fingers)


def grasping_primitives(spec) -> list[str]:
    """The primitives that close the hand on the object: those with a Fingers Close part."""
    from drake_hds.skills.spec import FingersCloseConfig

    return [name for name, mp in spec.primitives.items()
            if any(isinstance(part.primitive, FingersCloseConfig) for part in mp.parts)]


def completed_skill(built: ScenarioDiagram, signals: dict[str, np.ndarray]) -> str | None:
    """The sequence skill under the root that completed (see
    :func:`drake_hds.outputs.metrics.completed_skill`)."""
    spec = built.hierarchy.spec
    children = [c for c in spec.skills[spec.root].children if c in spec.skills]
    return metrics.completed_skill(
        children,
        {c: float(signals[f"{c}.activation"][-1]) for c in children},
        {c: float(signals[f"{c}.g"][-1]) for c in children},
    )


def _lift_time(built, signals: dict[str, np.ndarray]) -> float | None:
    """:func:`metrics.lift_time` of the target object, held where its grasp was logged."""
    t, height = signals["t"], signals["object.height"]
    if "object.grasp" not in signals:
        return metrics.lift_time(t, height)
    plant = built.scene.plant
    weight = built.target.default_mass() * -plant.gravity_field().gravity_vector()[2]
    return metrics.lift_time(t, height, held_load=signals["object.grasp"][1], weight=weight)


def beyond_reach(built: ScenarioDiagram, position) -> bool:
    """Whether the target object at ``position`` (world, 3) is beyond every reach
    responsibility of the parts that read its situation (each below 1/2); False where no part
    has one."""
    target = f"{built.target_name}::{built.target.name()}"
    models = [r for body, r in built.hierarchy.reach.values() if body == target]
    return bool(models) and all(Responsibility(r)(position) < 0.5 for r in models)


def arm_from_ready(built: ScenarioDiagram, context) -> float:
    """The largest distance [rad] of an arm joint from the scene's ready posture."""
    scene = built.scene
    plant_context = scene.plant.GetMyContextFromRoot(context)
    q = np.array([j.GetOnePosition(plant_context) for j in scene.arm_joints])
    return float(np.max(np.abs(q - scene.nominal_q_arm)))


def summarize(
    built: ScenarioDiagram,
    signals: dict[str, np.ndarray],
    context,
    *,
    wall_time: float,
    error: SimulationDivergedError | None = None,
    reference: dict[str, np.ndarray] | None = None,
) -> dict:
    """The run's summary.json (``reference``: the activations of the run without its
    disturbances, for ``reaction_time``, see :func:`~drake_hds.scenario.run.reference_activations`).

    The object keys are those of the target object (``built.target``, the skill spec's
    ``target``). Keys: ``scenario`` (name); ``object`` (the target's model name); ``success``
    (no error, the object at least SUCCESS_HEIGHT above the table at the end and touched by at
    least SUCCESS_FINGERS fingers); ``skill`` (the completed
    sequence skill, or null); ``events`` (each skill's and MP's activation switches, on above
    EVENT_ON (0.6) and off below EVENT_OFF (0.4), ``{"on": [t...], "off": [t...]}``);
    ``lift_time`` (when [s] the object was lifted: from then on to the end its lowest point
    stayed more than LIFT_HEIGHT above the table top and, where the skill grasps it (a Fingers
    Close part names it), the fingers carried at least HELD_LOAD_FRACTION (half) of its weight;
    null if it is not lifted at the end; an object that tips over, bounces or is thrown up is
    not lifted); ``left_table`` (the first time [s] it was
    more than LEFT_TABLE_DEPTH below the table top, i.e. it fell off the table, or null);
    ``dropped`` (it was lifted above SUCCESS_HEIGHT and came back below LIFT_HEIGHT);
    ``outcome`` (one of :data:`~drake_hds.outputs.metrics.OUTCOMES`, the first that holds:
    diverged; left_table; lifted (success); dropped; out_of_reach (at the end no child of the
    root is on, and the object is beyond every reach responsibility of the parts that read
    it, :func:`beyond_reach`); stalled (no on/off event and no active primitive coming
    STALL_PROGRESS (0.05) nearer its goal in the last STALL_TIME (2 s)); else not_finished,
    see :func:`~drake_hds.outputs.metrics.outcome`); ``arm_from_ready`` (the largest arm
    joint distance from the ready posture at the end [rad]);
    ``disturbance_time`` (the start of the first disturbance [s], or null; of one that starts
    after an event, when it did); ``disturbance_windows`` (each disturbance's [start, end] as it
    happened; one whose trigger never fired is left out); ``reaction_time`` (from then to the
    first sample at which an activation differs by more than REACTION_CHANGE (0.25) from the
    same run without its disturbances, simulated up to REACTION_WINDOW (2 s) after the
    disturbance; null if nothing changed); ``regrasp_count`` (grasp episodes after the first: on
    events of the primitives with a Fingers Close part, less one); ``reentry_count`` (how often
    a sequence re-entered an earlier stage: on events of a child after a later child of its
    sequence had come on); ``max_torque_jump`` (the largest change of an arm joint torque from
    one control step to the next within SWITCH_WINDOW of an on or off event [N m]);
    ``hand_rms_jerk`` (the RMS jerk of the hand's grasp centre from the activation time on
    [m/s^3]); ``final_object_height`` (its lowest point above the table top at the end [m]);
    ``final_object_position`` (its body frame's world position at the end [m]);
    ``fingers_in_contact`` (the fingers touching it at the end); ``sim_time`` and ``wall_time``
    [s]; ``stopped`` (null, or when and why the scenario's ``stop_when`` ended the run,
    ``{"time", "reason"}``); ``real_time_factor``; with a predictor,
    ``predicted_cost_rise_time`` (when C first exceeded PREDICTED_COST_RISE, or null) and
    ``max_predicted_cost``; in a scene with obstacles, ``robot_obstacle_contact`` (the first
    logged time any robot geometry touches one, or null) and ``min_obstacle_distance`` [m];
    ``error`` (only when the run stopped early).
    """
    t = signals["t"]
    spec = built.hierarchy.spec
    names = [*spec.primitives, *spec.skills]
    activations = {n: signals[f"{n}.activation"] for n in names if f"{n}.activation" in signals}
    events = metrics.activation_events(t, activations)
    sequences = {
        name: skill.children for name, skill in spec.skills.items()
        if skill.aggregation == "sequence"
    }
    disturbances = built.disturbances(context)
    disturbance_time = min(d.start for d in disturbances) if disturbances else None
    height = signals["object.height"]
    # The contact results are those of the step from the last state: none after a divergence.
    fingers = [] if error is not None else fingers_touching(
        built.scene, built.scene.plant.GetMyContextFromRoot(context), built.target
    )
    final_height = float(height[-1])
    sim_time = float(context.get_time())
    success = error is None and final_height >= SUCCESS_HEIGHT and len(fingers) >= SUCCESS_FINGERS
    left_table = metrics.left_table_time(t, height)
    dropped = metrics.dropped(t, height)
    final_position = [float(v) for v in signals["object.pose"][4:, -1]]
    root_on = any(activations[c][-1] > metrics.EVENT_OFF
                  for c in spec.skills[spec.root].children if c in activations)
    progress = {n: (signals[f"{n}.activation"], signals[f"{n}.g"]) for n in spec.primitives
                if f"{n}.activation" in signals and f"{n}.g" in signals}
    summary = {
        "scenario": built.scenario.name,
        "object": built.target_name,
        "success": bool(success),
        "skill": completed_skill(built, signals) if error is None else None,
        "events": events,
        "lift_time": _lift_time(built, signals),
        "left_table": left_table,
        "dropped": dropped,
        "outcome": metrics.outcome(
            diverged=error is not None, success=bool(success), left_table=left_table,
            dropped=dropped, out_of_reach=not root_on and beyond_reach(built, final_position),
            stalled=metrics.stalled(t, events, progress,
                                    start=built.scenario.activation_time)),
        "disturbance_time": disturbance_time,
        "disturbance_windows": [[d.start, d.start + d.duration] for d in disturbances],
        "reaction_time": metrics.reaction_time(t, activations, disturbance_time, reference),
        "regrasp_count": metrics.regrasp_count(events, grasping_primitives(spec)),
        "reentry_count": metrics.reentry_count(events, sequences),
        "max_torque_jump": (
            metrics.max_torque_jump(
                signals["actuation.t"], signals["actuation"][_arm_torque_rows(built.scene)],
                metrics.event_times(events),
            ) if "actuation" in signals else None
        ),
        "hand_rms_jerk": metrics.rms_jerk(
            t, signals["hand.velocity"], start=built.scenario.activation_time
        ),
        "final_object_height": final_height,
        "final_object_position": final_position,
        "arm_from_ready": arm_from_ready(built, context),
        "fingers_in_contact": fingers,
        "sim_time": sim_time,
        "stopped": _stop_reason(built, summary_time=sim_time, error=error,
                                left_table=left_table),
        "wall_time": float(wall_time),
        "real_time_factor": sim_time / wall_time if wall_time > 0 else None,
    }
    if "predicted_cost" in signals:
        cost = signals["predicted_cost"]
        above = np.flatnonzero(cost > PREDICTED_COST_RISE)
        summary["predicted_cost_rise_time"] = float(t[above[0]]) if above.size else None
        summary["max_predicted_cost"] = float(cost.max()) if cost.size else 0.0
    if "obstacle.distance" in signals:
        distance = signals["obstacle.distance"]
        touching = np.flatnonzero(distance <= 0.0)
        summary["robot_obstacle_contact"] = float(t[touching[0]]) if touching.size else None
        summary["min_obstacle_distance"] = float(distance.min())
    if error is not None:
        summary["error"] = str(error)
    return summary


def _stop_reason(built: ScenarioDiagram, *, summary_time: float,
                 error: SimulationDivergedError | None, left_table: float | None) -> dict | None:
    """``{"time", "reason"}`` of a run that its ``stop_when`` ended before ``duration``."""
    scenario = built.scenario
    h = scenario.plant_config.time_step
    if scenario.stop_when is None or error is not None or summary_time > scenario.duration - h / 2:
        return None
    reason = ("off the table" if left_table is not None and scenario.stop_when.off_table
              else f"held for {scenario.stop_when.lifted_for:g} s")
    return {"time": summary_time, "reason": reason}
