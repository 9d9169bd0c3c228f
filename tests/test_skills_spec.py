"""The skill spec (diagrams/grasp_box.yaml) and the builder's wiring, without long simulations.

Expected values are written out independently: the Table I matrices from the paper's notes,
the probabilistic OR and the g/r/p reductions by hand, the hierarchy's wiring from the
diagram's own connection map.
"""

from pathlib import Path

import numpy as np
import pytest
from paper_table_i import TABLE_I_W_G, TABLE_I_W_I, W0
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_hds.errors import InputError
from drake_hds.robot import add_robot_scene, set_robot_configuration
from drake_hds.skills import (
    add_skill_hierarchy,
    load_skill_spec,
)

SPEC = Path(__file__).resolve().parents[1] / "diagrams" / "grasp_box.yaml"



@pytest.fixture(scope="module")
def spec():
    return load_skill_spec(SPEC)


def test_grasp_box_spec_holds_table_one_and_section_four(spec):
    assert spec.root == "Grasp-Box"
    box = spec.skills["Grasp-Box"]
    assert box.children == ["Frontal", "Top", "Slide-and-Grasp"]
    assert box.aggregation == "competition"
    np.testing.assert_allclose(box.W_i, np.full((3, 3), -4.0) + np.eye(3) * (W0 + 4.0), atol=0)
    # w_r 4, not Section IV's 1.5, so that a skill that loses its responsibility goes off
    # (docs/deviations.md).
    assert (box.w_e, box.w_r, box.w_p, box.w_c) == (2.0, 4.0, 4.0, 4.0)
    frontal = spec.skills["Frontal"]
    assert frontal.children == ["Pre-Grasp", "Grasp", "Fingers-Open", "Fingers-Close", "Lift"]
    np.testing.assert_allclose(frontal.W_i, TABLE_I_W_I, atol=0)
    np.testing.assert_allclose(frontal.W_g, TABLE_I_W_G, atol=0)
    for name in ("Frontal", "Top", "Slide-and-Grasp"):
        s = spec.skills[name]
        assert (s.w_e, s.w_r, s.w_p, s.w_c) == (2.0, 4.0, 4.0, 0.0)
        assert (s.h, s.w0, s.beta) == (-1.8, 3.6, 5.0)
        assert all(0.1 <= t <= 0.2 for t in s.tau)
    # Fingers-Close is shared by the three sequence skills; the flat-book skills pre-shape
    # the fingers in their own primitives, so Fingers-Open belongs to Frontal alone.
    assert spec.parents()["Fingers-Open"] == ["Frontal"]
    assert spec.parents()["Fingers-Close"] == ["Frontal", "Top", "Slide-and-Grasp"]
    order = spec.skill_order()
    assert order[0] == "Grasp-Box" and set(order[1:]) == {"Frontal", "Top", "Slide-and-Grasp"}


def _write(tmp_path, text, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _edited(old, new, count=1):
    text = SPEC.read_text()
    assert text.count(old) >= count, old
    return text.replace(old, new, count)


BAD_SPECS = [
    (
        ("children: [Pre-Grasp, Grasp, Fingers-Open, Fingers-Close, Lift]",
         "children: [Pre-Grasp, Grasp, Fingers-Open, Fingers-Clos, Lift]"),
        "bad.yaml: skills.Frontal.children[3]: unknown primitive or skill 'Fingers-Clos'",
    ),
    (
        ("    W_i: [[3.6, -4.0, 0.0, -4.0, 0.0],\n          [0.0, 3.6, 0.0, 0.0, -4.0],\n",
         "    W_i: [[3.6, -4.0, 0.0, -4.0, 0.0],\n"),
        "bad.yaml: skills.Frontal.W_i: expected a 5x5 matrix (one row and column per child), "
        "got shape (4, 5)",
    ),
    (
        ("    W_g: [[0.0, 0.0, 0.0, 0.0, 0.0],\n          [-0.8, 0.0, -0.8, 0.0, 0.0],",
         "    W_g: [[0.0, 0.0, 0.0, 0.0, 0.0],\n          [-0.8, .nan, -0.8, 0.0, 0.0],"),
        "bad.yaml: skills.Frontal.W_g[1][1]: expected a number, got NaN",
    ),
    (
        ("    W_i: [[3.6, -4.0, 0.0, -4.0, 0.0],", "    W_i: [[3.0, -4.0, 0.0, -4.0, 0.0],"),
        "bad.yaml: skills.Frontal.W_i[0][0]: the diagonal of W_i is the self-excitation and "
        "must equal w0 = 3.6, got 3.0",
    ),
    (
        ("root: Grasp-Box", "root: Grasp-Box\ncolour: red"),
        "bad.yaml: colour: unknown key (expected one of [",
    ),
    (
        ("    aggregation: competition", "    aggregation: competition\n    gain: 3"),
        "bad.yaml: skills.Grasp-Box.gain: unknown key",
    ),
    (
        ("    aggregation: competition", "    aggregation: competition\n    gate_children: maybe"),
        "bad.yaml: skills.Grasp-Box.gate_children: expected true or false, got 'maybe'",
    ),
    (
        ("root: Grasp-Box", "root: Grasp-Bx"),
        "bad.yaml: root: expected one of the skills ['Frontal', 'Grasp-Box', 'Slide-and-Grasp', "
        "'Top'], got 'Grasp-Bx'",
    ),
    (
        ("children: [Top-Pre-Grasp, Top-Grasp, Fingers-Close, Top-Lift]",
         "children: [Top-Pre-Grasp, Top-Grasp, Fingers-Close, Frontal]"),
        "bad.yaml: primitives.Top-Lift: not used by any skill",
    ),
    (
        ("      coordinate: !RelativeOrientation\n"
         "        {frame: hand::bh_grasp_frame, relative_to: book::book,\n"
         "         reference_rpy_deg: [90.0, -90.0, 90.0]}",
         "      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: "
         "book::book}"),
        "bad.yaml: primitives.Pre-Grasp.parts[1].primitive: expected a position, height or "
        "joint primitive (not an !OrientationAttractorConfig)",
    ),
    (
        ("        goal: [-0.12, 0.0, 0.0]", "        goal: [-0.12, 0.0]"),
        "bad.yaml: primitives.Pre-Grasp.parts[0].primitive.goal: expected 3 numbers (the size "
        "of the !RelativePosition coordinate), got 2",
    ),
    (
        ("        goal: [0.0, 0.0, 0.18]\n        goal_reference: latched\n        gain: 4.0",
         "        goal: [0.0, 0.0, 0.18]\n        goal_reference: later\n        gain: 4.0"),
        "bad.yaml: primitives.Lift.parts[0].primitive.goal_reference: expected 'fixed' or "
        "'latched', got 'later'",
    ),
    (
        ("        max_speed: 0.7\n        goal_range: 0.15\n",
         "        max_speed: -0.7\n        goal_range: 0.15\n"),
        "bad.yaml: primitives.Pre-Grasp.parts[0].primitive.max_speed: expected a finite "
        "number > 0, got -0.7",
    ),
    (
        ("    - name: position\n", "    - name: orientation\n"),
        "bad.yaml: primitives.Pre-Grasp.parts[1].name: expected a name unique within "
        "Pre-Grasp, 'orientation' repeats",
    ),
    (
        ("      situation: {body: book::book, signal: position}\n",
         "      situation: {body: book::book, signal: colour}\n"),
        "bad.yaml: primitives.Pre-Grasp.parts[0].situation.signal: expected one of "
        "['position', 'up_axis'], got 'colour'",
    ),
    (
        ("      situation: {body: book::book, signal: position}\n", ""),
        "bad.yaml: primitives.Pre-Grasp.parts[0].situation: expected {body: '<model>::<body>', "
        "signal: ...} for the responsibility model !ReachResponsibility, got none",
    ),
    (
        ("{frame: hand::bh_grasp_frame, relative_to: book::book}",
         "{frame: hand::bh_grasp_frame, relative_to: book::book, axes: sideways}"),
        "bad.yaml: primitives.Pre-Grasp.parts[0].coordinate.axes: expected 'frame', 'heading', "
        "'across' or 'world', got 'sideways'",
    ),
    (
        ("{frame: hand::bh_grasp_frame, relative_to: book::book}",
         "{frame: hand::bh_grasp_frame, relative_to: book::book, axes: across}"),
        "bad.yaml: primitives.Pre-Grasp.parts[0].coordinate.facing: expected a frame "
        "'<model>::<frame>' with axes 'across' (and only then), got ''",
    ),
    (
        ("        grasped_body: book::book\n", ""),
        "bad.yaml: primitives.Fingers-Close.parts[0].primitive.grasped_body: expected the body "
        "the fingers grasp",
    ),
]


@pytest.mark.parametrize("edit, message", BAD_SPECS)
def test_bad_spec_fails_with_the_file_key_and_expectation(tmp_path, edit, message):
    path = _write(tmp_path, _edited(*edit))
    with pytest.raises(InputError) as info:
        load_skill_spec(path)
    assert str(info.value).startswith(str(tmp_path / "bad.yaml")), str(info.value)
    assert message.replace("bad.yaml", str(path).split("/")[-1]) in str(info.value)
    assert "\n" not in str(info.value)


CYCLE = """
root: A
primitives:
  M:
    parts:
    - name: fingers
      coordinate: !JointPositions {}
      primitive: !FingersOpenConfig {goal: [0.0, 0.6, 0.6, 0.0]}
skills:
  A: {children: [B], W_i: [[3.6]], W_g: [[0.0]]}
  B: {children: [C, M], W_i: [[3.6, 0.0], [0.0, 3.6]], W_g: [[0.0, 0.0], [0.0, 0.0]]}
  C: {children: [B], W_i: [[3.6]], W_g: [[0.0]]}
"""


def test_cycle_of_skills_is_rejected(tmp_path):
    path = _write(tmp_path, CYCLE)
    with pytest.raises(InputError, match=r"bad.yaml: skills: expected a hierarchy without "
                                         r"cycles, got B -> C -> B"):
        load_skill_spec(path)
    # Without the back edge the same file loads.
    fixed = CYCLE.replace("C: {children: [B], W_i: [[3.6]], W_g: [[0.0]]}",
                          "C: {children: [M], W_i: [[3.6]], W_g: [[0.0]]}")
    assert load_skill_spec(_write(tmp_path, fixed, "ok.yaml")).skill_order() == ["A", "B", "C"]


def _build(path):
    spec = load_skill_spec(path)
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_upright")
    return lambda: add_skill_hierarchy(builder, spec=spec, scene=scene)


BAD_PLANT_NAMES = [
    (
        ("      coordinate: !JointPositions {}\n      primitive: !FingersOpenConfig",
         "      coordinate: !JointPositions {joints: [hand::bh_j11, hand::bh_j12, "
         "hand::bh_j22, hand::bh_j99]}\n      primitive: !FingersOpenConfig"),
        r"bad.yaml: primitives.Fingers-Open.parts\[0\].coordinate.joints\[3\]: unknown joint "
        r"'hand::bh_j99', expected one of \[.*'hand::bh_j11'",
    ),
    (
        ("      coordinate: !JointPositions {}\n      primitive: !FingersOpenConfig",
         "      coordinate: !JointPositions {joints: [arm::wam_joint1, hand::bh_j12, "
         "hand::bh_j22, hand::bh_j32]}\n"
         "      primitive: !FingersOpenConfig"),
        r"bad.yaml: primitives.Fingers-Open.parts\[0\].coordinate.joints\[0\]: expected an "
        r"actuated hand joint",
    ),
    (
        ("{frame: hand::bh_grasp_frame, relative_to: book::book}",
         "{frame: hand::bh_grasp_frme, relative_to: book::book}"),
        r"bad.yaml: primitives.Pre-Grasp.parts\[0\].coordinate.frame: unknown frame "
        r"'hand::bh_grasp_frme', expected one of \[.*'hand::bh_grasp_frame'",
    ),
    (
        ("{frame: hand::bh_grasp_frame, relative_to: book::book}",
         "{frame: hand::bh_grasp_frame, relative_to: cup::cup}"),
        r"bad.yaml: primitives.Pre-Grasp.parts\[0\].coordinate.relative_to: unknown model "
        r"'cup' in 'cup::cup', expected one of \[.*'book'",
    ),
    (
        ("{frame: hand::bh_grasp_frame, relative_to: book::book}",
         "{frame: bh_grasp_frame, relative_to: book::book}"),
        r"bad.yaml: primitives.Pre-Grasp.parts\[0\].coordinate.frame: expected a frame named "
        r"'<model>::<frame>', got 'bh_grasp_frame'",
    ),
    (
        ("      situation: {body: book::book, signal: position}\n",
         "      situation: {body: book::cover, signal: position}\n"),
        r"bad.yaml: primitives.Pre-Grasp.parts\[0\].situation.body: unknown body "
        r"'book::cover', expected one of \['book::book'\]",
    ),
    (
        ("        grasped_body: book::book\n", "        grasped_body: table::leg\n"),
        r"bad.yaml: primitives.Fingers-Close.parts\[0\].primitive.grasped_body: unknown body "
        r"'table::leg'",
    ),
]


@pytest.mark.parametrize("edit, message", BAD_PLANT_NAMES)
def test_names_the_plant_lacks_are_rejected_by_the_builder(tmp_path, edit, message):
    build = _build(_write(tmp_path, _edited(*edit)))
    with pytest.raises(InputError, match=message) as info:
        build()
    assert "\n" not in str(info.value)


def _hierarchy_diagram(spec, scene_name="book_upright"):
    """The plant and the hierarchy, its root activation 1 and no predicted cost."""
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=scene_name)
    hierarchy = add_skill_hierarchy(builder, spec=spec, scene=scene)
    for port, value in (("root_activation", 1.0), ("predicted_cost", 0.0)):
        source = builder.AddSystem(ConstantVectorSource([value]))
        builder.Connect(source.get_output_port(), hierarchy.diagram.GetInputPort(port))
    return builder.Build(), hierarchy


@pytest.fixture(scope="module")
def built(spec):
    return _hierarchy_diagram(spec)


def test_every_part_is_its_own_controller_task_named_after_the_spec(spec, built):
    _, hierarchy = built
    expected = []
    for mp, entry in spec.primitives.items():
        if len(entry.parts) == 1:
            expected.append(mp)
        else:
            expected += [f"{mp}.{p.name}" for p in entry.parts]
    assert [t.name for t in hierarchy.controller.tasks] == expected
    assert "Pre-Grasp.position" in expected and "Grasp.position" in expected
    assert set(hierarchy.ad_systems) == set(spec.skills)
    for name, ad in hierarchy.ad_systems.items():
        assert ad.get_name() == name
        assert ad.names == spec.skills[name].children
    assert set(hierarchy.mp_systems) == set(spec.primitives)
    assert hierarchy.primitives["Pre-Grasp"] == ["Pre-Grasp.position", "Pre-Grasp.orientation"]
    assert [p.name for p in hierarchy.mp_systems["Pre-Grasp"].parts] == [
        "Pre-Grasp.position", "Pre-Grasp.orientation"]
    # Parts on one coordinate are evaluated once (Pre-Grasp's and Grasp's positions).
    kinematics = hierarchy.kinematics
    assert (kinematics.coordinate_index("Pre-Grasp.position")
            == kinematics.coordinate_index("Grasp.position"))
    assert len(kinematics.coordinates) < len(expected)


def test_wiring_follows_fig_3(built):
    """Every connection inside the hierarchy, from Drake's connection map: parents' child
    activations to children, children's signals to parents, the kinematics, situation and
    sensor to the primitives, the primitives' commands to the controller; no Multiplexer
    or Demultiplexer but the state vector's."""
    _, hierarchy = built
    sub = hierarchy.diagram
    links = {}
    for (dst_sys, dst_port), (src_sys, src_port) in sub.connection_map().items():
        links[(dst_sys.get_name(), dst_sys.get_input_port(dst_port).get_name())] = (
            src_sys.get_name(), src_sys.get_output_port(src_port).get_name())
    # Frontal's activation: element 0 of Grasp-Box's child activations.
    assert links[("Frontal", "Grasp-Box.child_activation")] == ("Grasp-Box", "child_activation")
    assert hierarchy.ad_systems["Frontal"].parents[0].index == 0
    assert hierarchy.ad_systems["Slide-and-Grasp"].parents[0].index == 2
    # An MP of one parent reads that parent's vector at its neuron.
    pre_grasp = hierarchy.mp_systems["Pre-Grasp"]
    assert links[("Pre-Grasp", "Frontal.child_activation")] == ("Frontal", "child_activation")
    assert [(p.name, p.size, p.index) for p in pre_grasp.parents] == [
        ("Frontal.child_activation", 5, 0)]
    # A shared MP reads its three parents and combines them itself.
    close = hierarchy.mp_systems["Fingers-Close"]
    assert [(p.name, p.index) for p in close.parents] == [
        ("Frontal.child_activation", 3), ("Top.child_activation", 2),
        ("Slide-and-Grasp.child_activation", 2)]
    # Children report g, r, p upwards, MPs and ADs alike.
    assert links[("Grasp-Box", "Top.signals")] == ("Top", "signals")
    assert links[("Frontal", "Pre-Grasp.signals")] == ("Pre-Grasp", "signals")
    # Every primitive reads the one kinematics, the situation and (Close) the sensor.
    assert links[("Pre-Grasp", "task_state")] == ("task_kinematics", "task_states")
    assert links[("Pre-Grasp", "situation")] == ("situation", "situation")
    assert links[("Fingers-Close", "grasp")] == ("book::book.grasp", "grasp")
    assert links[("task_space_controller", "Grasp.command")] == ("Grasp", "command")
    assert links[("task_space_controller", "task_jacobians")] == (
        "task_kinematics", "jacobians")
    muxes = [s.get_name() for s in sub.GetSystems()
             if type(s).__name__ in ("Multiplexer", "Demultiplexer")]
    assert muxes == ["state"]


def test_situation_and_responsibilities_at_the_start(built):
    diagram, hierarchy = built
    context = diagram.CreateDefaultContext()
    scene = hierarchy.scene
    set_robot_configuration(scene, scene.plant.GetMyMutableContextFromRoot(context))
    # The MPs' initialisation events set y_hat = y; the MPs and ADs hold their outputs in
    # discrete state, which UpdateHeldOutputs sets at these states (as the first update does).
    diagram.ExecuteInitializationEvents(context)
    hierarchy.UpdateHeldOutputs(context)
    situation = hierarchy.situation
    situation_context = situation.GetMyContextFromRoot(context)
    book = scene.objects["book"]
    values = situation.get_situation_output_port().Eval(situation_context)
    up = values[situation.start(book, "up_axis"):][:3]
    X_WB = book.EvalPoseInWorld(scene.plant.GetMyContextFromRoot(context))
    np.testing.assert_allclose(up, X_WB.rotation().matrix()[:, 2], atol=1e-12)
    position = values[situation.start(book, "position"):][:3]
    np.testing.assert_allclose(position, X_WB.translation(), atol=1e-12)

    def r(name):
        return hierarchy.diagram.GetOutputPort(f"{name}.signals").Eval(
            hierarchy.diagram.GetMyContextFromRoot(context))[1]

    # Upright book: Frontal responsible, Top less (the next best), Slide-and-Grasp not.
    assert r("Frontal") > 0.95
    assert r("Top") == pytest.approx(0.85, abs=1e-6)
    assert r("Slide-and-Grasp") < 0.05


ALL_KINDS = """
root: S
skills:
  S: {children: [M], W_i: [[3.6]], W_g: [[0.0]]}
primitives:
  M:
    parts:
    - name: near
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: book::book, p_FQ_F: [0.0, 0.0, 0.1]}
      primitive: !LinearAttractorConfig {goal: [0.0, 0.0, 0.0]}
    - name: above
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: heading, origin: top}
      primitive: !LinearAttractorConfig {goal: [0.0, 0.0, 0.0]}
    - name: across
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: across,
         facing: arm::wam_base}
      primitive: !OrientationAttractorConfig {}
    - name: height
      coordinate: !HeightAbove {frame: hand::bh_grasp_frame, surface: table::table_top}
      primitive: !LinearAttractorConfig {goal: [0.0]}
    - name: fingers
      coordinate: !JointPositions {joints: [hand::bh_j12]}
      primitive: !LinearAttractorConfig {goal: [0.0]}
"""


def test_each_coordinate_kind_measures_what_its_frames_say(tmp_path):
    """y of every kind against the frames' world poses, for a book turned by 30 deg."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    spec = load_skill_spec(_write(tmp_path, ALL_KINDS))
    diagram, hierarchy = _hierarchy_diagram(spec)
    scene = hierarchy.scene
    context = diagram.CreateDefaultContext()
    plant = scene.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    set_robot_configuration(scene, plant_context)
    X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, np.radians(30)), [0.75, -0.35, 0.87])
    plant.SetFreeBodyPose(plant_context, scene.objects["book"], X_WB)
    X_WH = scene.hand_frame.CalcPoseInWorld(plant_context)
    table = plant.GetFrameByName("table_top").CalcPoseInWorld(plant_context)

    kinematics = hierarchy.kinematics
    states = kinematics.get_task_states_output_port().Eval(
        kinematics.GetMyContextFromRoot(context))

    def y(part):
        k = kinematics.coordinate_index(f"M.{part}")
        return states[kinematics.task_state_slice(k)][: kinematics.coordinates[k].num_y]

    np.testing.assert_allclose(y("near"), X_WB.inverse() @ (X_WH @ [0, 0, 0.1]), atol=1e-12)
    R_WAh = RotationMatrix.MakeZRotation(np.radians(30))
    p_WO = X_WB.translation() + [0, 0, 0.12]
    np.testing.assert_allclose(
        y("above"), R_WAh.inverse() @ (X_WH.translation() - p_WO), atol=1e-12
    )
    # Across: x along the book's thickness (its y axis, 3 cm), y towards the arm's base.
    x = X_WB.rotation().matrix()[:, 1]
    if np.cross([0, 0, 1], x) @ -X_WB.translation() < 0:
        x = -x
    R_WG = RotationMatrix.MakeZRotation(np.arctan2(x[1], x[0]))
    R_GH = RotationMatrix(Quaternion(y("across")))
    np.testing.assert_allclose(
        (R_WG @ R_GH).matrix(), X_WH.rotation().matrix(), atol=1e-12
    )
    np.testing.assert_allclose(
        y("height"), [(table.inverse() @ X_WH.translation())[2]], atol=1e-12
    )
    np.testing.assert_allclose(
        y("fingers"), [plant.GetJointByName("bh_j12").get_angle(plant_context)], atol=0
    )


def test_body_situation_reads_floating_and_welded_bodies_alike():
    """The book (floating: read from q) and the table top (welded: from the kinematics)."""
    from drake_hds.skills import BodySituation

    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene="book_flat")
    plant = scene.plant
    table = plant.GetBodyByName("table_top", scene.table)
    situation = BodySituation(plant, [(scene.objects["book"], "up_axis"), (table, "position"),
                                      (table, "up_axis"), (scene.objects["book"], "up_axis")])
    context = situation.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    situation.get_plant_state_input_port().FixValue(
        context, plant.GetPositionsAndVelocities(plant_context))
    values = situation.get_situation_output_port().Eval(context)

    def signal(body, name):
        return values[situation.start(body, name):][:3]

    np.testing.assert_allclose(
        signal(scene.objects["book"], "up_axis"),
        scene.objects["book"].EvalPoseInWorld(plant_context).rotation().matrix()[:, 2], atol=1e-12)
    np.testing.assert_allclose(signal(table, "position"), [0.45, 0.0, 0.75], atol=1e-12)
    np.testing.assert_allclose(signal(table, "up_axis"), [0, 0, 1], atol=1e-12)
    # One block per (body, signal), the repeated one once.
    assert values.size == 9
