"""The WAM + BarrettHand models against the published numbers (typed here from the WAM manual,
libbarrett's wam7w.conf and the BH8 kinematics), computed independently of the model files."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_hds.errors import InputError
from drake_hds.robot import (
    FRONTAL_PRE_GRASP_Q_ARM,
    MODELS_DIR,
    JointPdController,
    JointPdGains,
    add_joint_pd_controller,
    add_robot_scene,
    set_default_robot_configuration,
    set_robot_configuration,
    solve_arm_ik,
)

# Standard DH (a, alpha, d), WAM manual Table 5.
DH = [
    (0.0, -np.pi / 2, 0.0),
    (0.0, np.pi / 2, 0.0),
    (0.045, -np.pi / 2, 0.55),
    (-0.045, np.pi / 2, 0.0),
    (0.0, -np.pi / 2, 0.30),
    (0.0, np.pi / 2, 0.0),
    (0.0, 0.0, 0.06),
]
# mass, COM, Ixx Iyy Izz, Pxy Pxz Pyz (products of inertia), wam7w.conf.
INERTIALS = [
    (
        10.7677,
        (-0.00443, 0.12189, -0.00066),
        (0.13488033, 0.11328369, 0.09046330),
        (-0.00213041, -0.00012485, 0.00068555),
    ),
    (
        3.8749,
        (-0.00237, 0.03106, 0.01542),
        (0.02140958, 0.01377875, 0.01558906),
        (0.00027172, 0.00002461, -0.00181920),
    ),
    (
        1.8023,
        (-0.03826, 0.20751, 0.00003),
        (0.05911077, 0.00324550, 0.05927043),
        (-0.00249612, 0.00000738, -0.00001767),
    ),
    (
        2.17266212,
        (0.00553408, 0.00006822, 0.11927695),
        (0.01067491, 0.01058659, 0.00282036),
        (0.00004503, -0.00135557, -0.00011002),
    ),
    (
        0.35655692,
        (0.00005483, 0.02886286, 0.00148493),
        (0.00037112, 0.00019434, 0.00038209),
        (-0.00000008, -0.00000003, -0.00001613),
    ),
    (
        0.40915886,
        (-0.00005923, -0.01686123, 0.02419052),
        (0.00054889, 0.00023846, 0.00045133),
        (0.00000019, -0.00000010, -0.00004430),
    ),
    (
        0.07548270,
        (0.00014836, 0.00007252, -0.00335185),
        (0.00003911, 0.00003877, 0.00007614),
        (0.00000019, 0.0, 0.0),
    ),
]
LIMITS = [
    (-2.6, 2.6),
    (-2.0, 2.0),
    (-2.8, 2.8),
    (-0.9, 3.1),
    (-4.76, 1.24),
    (-1.6, 1.6),
    (-3.0, 3.0),
]
EFFORT = [62.6, 84.2, 50.1, 26.8, 6.9, 6.9, 1.36]
VELOCITY = [1.571, 1.047, 2.094, 2.094, 4.189, 4.189, 1.047]


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def dh_fk(q):
    """T_0^i for i = 1..7 from the standard DH table (numpy only)."""
    T = np.eye(4)
    out = []
    for (a, alpha, d), qi in zip(DH, q, strict=True):
        T = T @ _rot_z(qi) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rot_x(alpha)
        out.append(T.copy())
    return out


def _rotation_angle(R):
    """Angle of rotation R (accurate near 0: atan2 of the skew part and the trace)."""
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return np.arctan2(np.linalg.norm(w), 0.5 * (np.trace(R) - 1.0))


@pytest.fixture(scope="module")
def scene():
    return add_robot_scene(DiagramBuilder(), scene="book_upright")


def test_fk_matches_dh_table_at_random_configurations(scene):
    plant = scene.plant
    context = plant.CreateDefaultContext()
    frame0 = plant.GetFrameByName("wam_frame0", scene.arm)
    links = [plant.GetBodyByName(f"wam_link{i}", scene.arm).body_frame() for i in range(1, 8)]
    rng = np.random.default_rng(20240611)
    lo, hi = np.array(LIMITS).T
    for _ in range(20):
        q = rng.uniform(lo, hi)
        set_robot_configuration(scene, context, q_arm=q)
        for T_expected, frame in zip(dh_fk(q), links, strict=True):
            X = plant.CalcRelativeTransform(context, frame0, frame)
            np.testing.assert_allclose(X.translation(), T_expected[:3, 3], atol=1e-9, rtol=0)
            R_err = X.rotation().matrix().T @ T_expected[:3, :3]
            assert _rotation_angle(R_err) < 1e-9


def test_shoulder_is_0346_above_the_base_mounting_face(scene):
    plant = scene.plant
    context = plant.CreateDefaultContext()
    X = plant.CalcRelativeTransform(
        context,
        plant.GetFrameByName("wam_base", scene.arm),
        plant.GetFrameByName("wam_frame0", scene.arm),
    )
    np.testing.assert_allclose(X.translation(), [0, 0, 0.346], atol=1e-12)


def test_link_masses_coms_and_inertias_match_the_table(scene):
    plant = scene.plant
    total = 0.0
    for i, (m, com, I_diag, P) in enumerate(INERTIALS, start=1):
        body = plant.GetBodyByName(f"wam_link{i}", scene.arm)
        M = body.default_spatial_inertia()
        np.testing.assert_allclose(M.get_mass(), m, rtol=1e-12)
        np.testing.assert_allclose(M.get_com(), com, atol=1e-12)
        I_cm = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        Pxy, Pxz, Pyz = P
        expected = np.array(
            [[I_diag[0], -Pxy, -Pxz], [-Pxy, I_diag[1], -Pyz], [-Pxz, -Pyz, I_diag[2]]]
        )
        np.testing.assert_allclose(I_cm, expected, atol=1e-12)
        total += M.get_mass()
    np.testing.assert_allclose(total, sum(r[0] for r in INERTIALS), rtol=1e-12)
    np.testing.assert_allclose(total, 19.45876060, atol=1e-8)


def test_joint_limits_efforts_velocities_match(scene):
    for joint, (lo, hi), vel in zip(scene.arm_joints, LIMITS, VELOCITY, strict=True):
        np.testing.assert_allclose(joint.position_lower_limits(), [lo], rtol=0, atol=1e-12)
        np.testing.assert_allclose(joint.position_upper_limits(), [hi], rtol=0, atol=1e-12)
        np.testing.assert_allclose(joint.velocity_upper_limits(), [vel], atol=1e-12)
    plant = scene.plant
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices()]
    np.testing.assert_allclose([a.effort_limit() for a in actuators[:7]], EFFORT, atol=1e-12)
    hand_ranges = {
        "bh_j11": np.pi,
        "bh_j12": 2.443,
        "bh_j22": 2.443,
        "bh_j32": 2.443,
        "bh_j13": 0.838,
        "bh_j23": 0.838,
        "bh_j33": 0.838,
        "bh_j21": np.pi,
    }
    for name, upper in hand_ranges.items():
        joint = plant.GetJointByName(name, scene.hand)
        np.testing.assert_allclose(joint.position_lower_limits(), [0.0], atol=1e-12)
        np.testing.assert_allclose(joint.position_upper_limits(), [upper], atol=1e-12)


def test_rotor_inertia_reflects_onto_the_joints(scene):
    plant = scene.plant
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices()]
    rotor = [9.293e-5] * 4 + [1.472e-5] * 2 + [1.349e-6]
    # J2/J3 and J5/J6: differential ratio N per motor pair, two rotors: rotor * N^2 / 2.
    reflected = [
        9.293e-5 * 42.0**2,
        9.293e-5 * 56.5**2 / 2,
        9.293e-5 * 33.63**2 / 2,
        9.293e-5 * 18.0**2,
        1.472e-5 * 18.96**2 / 2,
        1.472e-5 * 18.96**2 / 2,
        1.349e-6 * 14.93**2,
    ]
    np.testing.assert_allclose([a.default_rotor_inertia() for a in actuators[:7]], rotor)
    np.testing.assert_allclose(
        [a.default_reflected_inertia() for a in actuators[:7]], reflected, rtol=2e-3
    )


def test_eleven_actuators_seven_arm_four_hand(scene):
    plant = scene.plant
    assert plant.num_actuators() == 11
    names = [plant.get_joint_actuator(a).joint().name() for a in plant.GetJointActuatorIndices()]
    assert names == [f"wam_joint{i}" for i in range(1, 8)] + [
        "bh_j11",
        "bh_j12",
        "bh_j22",
        "bh_j32",
    ]
    assert [j.name() for j in scene.hand_actuated_joints] == [
        "bh_j11",
        "bh_j12",
        "bh_j22",
        "bh_j32",
    ]
    assert len(scene.arm_joints) == 7 and len(scene.nominal_q_arm) == 7
    assert plant.num_constraints() == 4


def _modified_dh(a, alpha, d, theta):
    return _rot_x(alpha) @ _trans(a, 0, 0) @ _rot_z(theta) @ _trans(0, 0, d)


def test_fingertips_match_the_bh8_modified_dh_table(scene):
    Aw, A1, A2, A3, Dw, D3, Phi3 = 0.025, 0.05, 0.07, 0.05, 0.084, 0.0095, np.deg2rad(42)
    r, j = [-1, 1, 0], [1, 1, -1]
    plant = scene.plant
    context = plant.CreateDefaultContext()
    base = plant.GetFrameByName("bh_base", scene.hand)
    rng = np.random.default_rng(7)
    for _ in range(10):
        spread = rng.uniform(0, np.pi)
        prox = rng.uniform(0, 2.443, 3)
        # Set all eight hand joints independently (kinematics only, couplings not applied).
        dist = rng.uniform(0, 0.838, 3)
        plant.GetJointByName("bh_j11", scene.hand).set_angle(context, spread)
        plant.GetJointByName("bh_j21", scene.hand).set_angle(context, spread)
        for k in range(3):
            plant.GetJointByName(f"bh_j{k + 1}2", scene.hand).set_angle(context, prox[k])
            plant.GetJointByName(f"bh_j{k + 1}3", scene.hand).set_angle(context, dist[k])
        for k in range(3):
            T = (
                _modified_dh(r[k] * Aw, 0, Dw, r[k] * spread - np.pi / 2 * j[k])
                @ _modified_dh(A1, np.pi / 2, 0, prox[k])
                @ _modified_dh(A2, 0, 0, dist[k] + Phi3)
                @ _modified_dh(A3, -np.pi / 2, D3, 0)
            )
            tip = plant.GetFrameByName(f"bh_finger{k + 1}_tip", scene.hand)
            X = plant.CalcRelativeTransform(context, base, tip)
            np.testing.assert_allclose(X.translation(), T[:3, 3], atol=1e-9, rtol=0)
            assert _rotation_angle(X.rotation().matrix().T @ T[:3, :3]) < 1e-9


def test_hand_masses(scene):
    plant = scene.plant
    base = plant.GetBodyByName("bh_base", scene.hand)
    np.testing.assert_allclose(base.default_mass(), 0.60858)
    np.testing.assert_allclose(base.default_com(), [5.0e-5, -0.0044561, 0.037268])
    for k in (1, 2, 3):
        finger = sum(
            plant.GetBodyByName(f"bh_finger{k}_{part}", scene.hand).default_mass()
            for part in ("knuckle", "proximal", "distal")
        )
        np.testing.assert_allclose(finger, 0.179, atol=1e-12)
    np.testing.assert_allclose(plant.GetBodyByName("bh_ft_sensor", scene.hand).default_mass(), 0.09)


def _simulate_hold(scene_name, q_hand_desired, duration, *, q_hand0=None):
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scene_name)
    set_default_robot_configuration(scene, q_hand=q_hand0)
    controller = add_joint_pd_controller(builder, scene=scene)
    source = builder.AddSystem(ConstantVectorSource(np.r_[scene.nominal_q_arm, q_hand_desired]))
    builder.Connect(source.get_output_port(), controller.get_desired_position_input_port())
    simulator = Simulator(builder.Build())
    return scene, simulator


def test_couplers_hold_distal_to_proximal_ratio_while_closing_freely():
    scene, simulator = _simulate_hold("book_upright", [0.3, 2.2, 2.2, 2.2], 1.0)
    plant = scene.plant
    context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    j = {
        n: plant.GetJointByName(n, scene.hand)
        for n in ("bh_j11", "bh_j21", "bh_j12", "bh_j13", "bh_j22", "bh_j23", "bh_j32", "bh_j33")
    }
    checked = 0
    for t in np.arange(0.02, 0.8, 0.02):
        simulator.AdvanceTo(t)
        for k in (1, 2, 3):
            prox = j[f"bh_j{k}2"].get_angle(context)
            dist = j[f"bh_j{k}3"].get_angle(context)
            if prox > 0.1:
                np.testing.assert_allclose(dist / prox, 1.0 / 3.0, rtol=0.01)
                checked += 1
        spread = j["bh_j11"].get_angle(context)
        if spread > 0.05:
            np.testing.assert_allclose(j["bh_j21"].get_angle(context), spread, rtol=0.01)
    # The fingers really closed (far beyond the checked threshold).
    assert j["bh_j12"].get_angle(context) > 2.0
    assert checked > 50


@pytest.mark.parametrize("scene_name", ["book_upright", "book_flat", "book_upright_obstacle"])
def test_scene_rests_for_one_second(scene_name):
    """From rest, with the robot held by PD + gravity compensation, no body moves > 1 mm."""
    scene, simulator = _simulate_hold(scene_name, np.zeros(4), 1.0)
    plant = scene.plant
    context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    bodies = [
        plant.get_body(b)
        for m in (scene.arm, scene.hand, scene.objects["book"].model_instance())
        for b in plant.GetBodyIndices(m)
    ]
    p0 = np.array([b.EvalPoseInWorld(context).translation() for b in bodies])
    simulator.AdvanceTo(1.0)
    p1 = np.array([b.EvalPoseInWorld(context).translation() for b in bodies])
    np.testing.assert_allclose(p1, p0, atol=1e-3, rtol=0)
    # The book rests on the table top.
    X_WB = scene.objects["book"].EvalPoseInWorld(context)
    half_height = 0.12 if scene_name != "book_flat" else 0.015
    np.testing.assert_allclose(
        X_WB.translation()[2], scene.table_top_height + half_height, atol=1e-3
    )


def test_adjacent_links_do_not_collide(scene):
    plant = scene.plant
    inspector = scene.scene_graph.model_inspector()
    checked = 0
    for m in (scene.arm, scene.hand):
        for j in plant.GetJointIndices(m):
            joint = plant.get_joint(j)
            ga = plant.GetCollisionGeometriesForBody(joint.parent_body())
            gb = plant.GetCollisionGeometriesForBody(joint.child_body())
            for a in ga:
                for b in gb:
                    assert inspector.CollisionFiltered(a, b), joint.name()
                    checked += 1
    assert checked > 10
    # And the filter is not everything: fingers still touch the book, the forearm the table.
    finger = plant.GetCollisionGeometriesForBody(
        plant.GetBodyByName("bh_finger3_distal", scene.hand)
    )[0]
    book = plant.GetCollisionGeometriesForBody(scene.objects["book"])[0]
    assert not inspector.CollisionFiltered(finger, book)
    forearm = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("wam_link4", scene.arm))[0]
    table = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("table_top", scene.table))[0]
    assert not inspector.CollisionFiltered(forearm, table)


def test_frontal_pre_grasp_configuration_reaches_the_book(scene):
    plant = scene.plant
    context = plant.CreateDefaultContext()
    set_robot_configuration(scene, context, q_arm=FRONTAL_PRE_GRASP_Q_ARM)
    p_WG = scene.hand_frame.CalcPoseInWorld(context).translation()
    p_WB = scene.objects["book"].EvalPoseInWorld(context).translation()
    assert 0.20 <= np.linalg.norm(p_WB - p_WG) <= 0.30
    lo = np.array([j.position_lower_limits()[0] for j in scene.arm_joints])
    hi = np.array([j.position_upper_limits()[0] for j in scene.arm_joints])
    q = FRONTAL_PRE_GRASP_Q_ARM
    assert np.all(q > lo + 0.3) and np.all(q < hi - 0.3)
    np.testing.assert_allclose(scene.table_top_height, 0.75, atol=1e-12)


def test_ik_round_trip(scene):
    plant = scene.plant
    context = plant.CreateDefaultContext()
    q = scene.nominal_q_arm + np.array([0.1, -0.1, 0.05, 0.1, -0.05, 0.1, 0.2])
    set_robot_configuration(scene, context, q_arm=q)
    X_WG = scene.hand_frame.CalcPoseInWorld(context)
    q_ik = solve_arm_ik(scene, X_WG=X_WG, q_arm_guess=scene.nominal_q_arm)
    set_robot_configuration(scene, context, q_arm=q_ik)
    X = scene.hand_frame.CalcPoseInWorld(context)
    np.testing.assert_allclose(X.translation(), X_WG.translation(), atol=2e-6)


def test_pd_gravity_compensation_is_the_inverse_dynamics_at_rest(scene):
    """With q = q_d and v = 0 the controller's torque equals the static torque that holds the
    robot, which plant.CalcInverseDynamics gives for zero acceleration (mapped through the
    couplings by virtual work)."""
    plant = scene.plant
    controller = JointPdController(scene=scene)
    ctx = controller.CreateDefaultContext()
    pc = plant.CreateDefaultContext()
    q_arm = scene.nominal_q_arm + 0.2
    q_hand = np.array([0.4, 0.9, 0.5, 1.2])
    set_robot_configuration(scene, pc, q_arm=q_arm, q_hand=q_hand)
    controller.get_estimated_state_input_port().FixValue(
        ctx, np.r_[plant.GetPositions(pc), plant.GetVelocities(pc)]
    )
    controller.get_desired_position_input_port().FixValue(ctx, np.r_[q_arm, q_hand])
    u = controller.get_actuation_output_port().Eval(ctx)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(pc, forces)  # gravity, as a force element
    tau = plant.CalcInverseDynamics(pc, np.zeros(plant.num_velocities()), forces)
    # Virtual work through the couplings: leader torque + ratio * follower torque.
    from drake_hds.robot import HAND_COUPLINGS

    expected = tau[scene.actuated_velocity_indices].copy()
    names = [j.name() for j in scene.actuated_joints]
    for follower, (leader, ratio) in HAND_COUPLINGS.items():
        v = plant.GetJointByName(follower, scene.hand).velocity_start()
        expected[names.index(leader)] += ratio * tau[v]
    np.testing.assert_allclose(u, expected, atol=1e-9)


# ---- bad input -------------------------------------------------------------------------------


def test_unknown_scene_name_raises():
    with pytest.raises(InputError, match="scene: expected one of"):
        add_robot_scene(DiagramBuilder(), scene="book_sideways")


def test_missing_scene_file_raises(tmp_path):
    with pytest.raises(InputError, match="no such model directives file"):
        add_robot_scene(DiagramBuilder(), scene=str(tmp_path / "nothing.dmd.yaml"))


def test_a_scene_without_objects_has_none_and_names_them_when_asked(tmp_path):
    text = (MODELS_DIR / "scenes" / "book_upright.dmd.yaml").read_text()
    text = text[: text.index("- add_model:\n    name: book")]
    path = tmp_path / "no_book.dmd.yaml"
    path.write_text(text)
    scene = add_robot_scene(DiagramBuilder(), scene=str(path))
    assert scene.objects == {}
    with pytest.raises(InputError, match=r"^target: expected one of the objects \[\] of the "
                       r"scene no_book.dmd.yaml, the scene has 0; name one$"):
        scene.object_body(key="target")


def test_a_scene_without_the_table_raises(tmp_path):
    text = (MODELS_DIR / "scenes" / "book_upright.dmd.yaml").read_text()
    start = text.index("- add_model:\n    name: table")
    end = text.index("- add_model:\n    name: arm")
    path = tmp_path / "no_table.dmd.yaml"
    path.write_text(text[:start] + text[end:])
    with pytest.raises(InputError, match="expected a model instance named 'table'"):
        add_robot_scene(DiagramBuilder(), scene=str(path))


def test_every_free_body_outside_the_robot_is_an_object(tmp_path):
    text = (MODELS_DIR / "scenes" / "book_upright.dmd.yaml").read_text()
    second = text[text.index("- add_model:\n    name: book"):text.index("# The floor")]
    second = second.replace("name: book", "name: other_book", 1).replace("0.8, -0.4", "0.8, 0.1")
    path = tmp_path / "two_books.dmd.yaml"
    path.write_text(text + second)
    scene = add_robot_scene(DiagramBuilder(), scene=str(path))
    assert list(scene.objects) == ["book", "other_book"]
    assert scene.object_body("other_book").name() == "book"
    with pytest.raises(InputError, match=r"the scene has 2; name one$"):
        scene.object_body()


def test_unparsable_scene_file_raises(tmp_path):
    path = tmp_path / "broken.dmd.yaml"
    path.write_text(
        "directives:\n- add_model:\n    name: arm\n    file: package://drake_hds/none.sdf\n"
    )
    with pytest.raises(InputError, match="broken.dmd.yaml"):
        add_robot_scene(DiagramBuilder(), scene=str(path))


def test_non_sap_or_continuous_config_raises():
    with pytest.raises(ValueError, match="discrete_contact_approximation: expected 'sap'"):
        add_robot_scene(
            DiagramBuilder(), scene="book_upright",
            plant_config=MultibodyPlantConfig(
                time_step=1e-3, discrete_contact_approximation="lagged"
            ),
        )
    with pytest.raises(ValueError, match="time_step: expected a discrete plant"):
        add_robot_scene(
            DiagramBuilder(), scene="book_upright",
            plant_config=MultibodyPlantConfig(time_step=0.0, discrete_contact_approximation="sap"),
        )


def test_bad_configuration_raises(scene):
    context = scene.plant.CreateDefaultContext()
    with pytest.raises(ValueError, match="q_arm: expected 7 finite"):
        set_robot_configuration(scene, context, q_arm=np.zeros(6))
    with pytest.raises(ValueError, match="q_hand: expected 4 finite"):
        set_robot_configuration(scene, context, q_hand=[0, 0, np.nan, 0])


def test_bad_gains_raise(scene):
    with pytest.raises(ValueError, match="gains.kp: expected 11"):
        JointPdController(scene=scene, gains=JointPdGains(kp=[1.0] * 10))
    with pytest.raises(ValueError, match="gains.kd: expected 11"):
        JointPdController(scene=scene, gains=JointPdGains(kd=[-1.0] * 11))


def test_unreachable_pose_raises(scene):
    from pydrake.math import RigidTransform

    with pytest.raises(ValueError, match="X_WG: hand pose .* is not reachable"):
        solve_arm_ik(scene, X_WG=RigidTransform([3.0, 0.0, 0.8]))


def test_models_dir_is_found_next_to_the_package():
    assert (MODELS_DIR / "package.xml").is_file()
    import drake_hds

    assert MODELS_DIR == Path(drake_hds.__file__).resolve().parents[1] / "models"


@pytest.mark.parametrize("scene_name", ["book_upright", "book_flat", "book_upright_obstacle"])
def test_floor_lies_under_the_table_and_touches_only_what_moves(scene_name):
    """The floor's top is at world z = 0, 0.75 m below the table top; welded to the world like
    the table and the WAM base, it is filtered against them by the plant itself, not against
    the book; and the robot at its nominal configuration is far above it."""
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scene_name)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant = scene.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    set_robot_configuration(scene, plant_context)
    inspector = scene.scene_graph.model_inspector()
    floor_body = plant.GetBodyByName("floor", plant.GetModelInstanceByName("floor"))
    (floor,) = plant.GetCollisionGeometriesForBody(floor_body)
    box = inspector.GetShape(floor)
    X_WG = floor_body.EvalPoseInWorld(plant_context) @ inspector.GetPoseInFrame(floor)
    np.testing.assert_allclose(X_WG.translation()[2] + box.height() / 2, 0.0, atol=1e-12)
    np.testing.assert_allclose(scene.table_top_height, 0.75, atol=1e-12)
    # It reaches at least 2 m beyond the table top on every side.
    table_body = plant.GetBodyByName("table_top", scene.table)
    (table,) = plant.GetCollisionGeometriesForBody(table_body)
    top = inspector.GetShape(table)
    X_WT = table_body.EvalPoseInWorld(plant_context) @ inspector.GetPoseInFrame(table)
    p_WT = X_WT.translation()
    assert box.width() / 2 >= abs(p_WT[0]) + top.width() / 2 + 2.0
    assert box.depth() / 2 >= abs(p_WT[1]) + top.depth() / 2 + 2.0

    welded = [plant.GetBodyByName("table_top", scene.table),
              plant.GetBodyByName("wam_base", scene.arm)]
    if scene_name == "book_upright_obstacle":
        welded.append(plant.GetBodyByName("obstacle_box"))
    for body in welded:
        for geometry in plant.GetCollisionGeometriesForBody(body):
            assert inspector.CollisionFiltered(floor, geometry), body.name()
    for geometry in plant.GetCollisionGeometriesForBody(scene.objects["book"]):
        assert not inspector.CollisionFiltered(floor, geometry)

    query = plant.get_geometry_query_input_port().Eval(plant_context)
    robot = {
        g for m in (scene.arm, scene.hand) for b in plant.GetBodyIndices(m)
        for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))
        if not inspector.CollisionFiltered(floor, g)
    }
    distances = {
        (pair.id_B if pair.id_A == floor else pair.id_A): pair.distance
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=10.0)
        if floor in (pair.id_A, pair.id_B)
    }
    assert robot and robot <= set(distances)
    assert min(distances[g] for g in robot) > 0.5
