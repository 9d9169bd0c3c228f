"""The contact configuration of the scenes (models/README.md): by default the hand's pads
touch the book with point contacts while the book rests on the table with a hydroelastic
patch; the ``<scene>_hydroelastic`` variants give the pads compliant hydroelastic patches."""

import numpy as np
import pytest
from pydrake.geometry import HydroelasticContactRepresentation
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_hds.errors import InputError
from drake_hds.robot import (
    DEFAULT_HAND_CONTACT,
    HAND_CONTACTS,
    HAND_PAD_RESOLUTION_HINTS,
    SCENES,
    HandContact,
    add_robot_scene,
    default_plant_config,
    hand_pad_geometries,
    resolve_scene,
    scene_names,
    set_robot_configuration,
)

PAD_BODIES = {"bh_base"} | {f"bh_finger{k}_{p}" for k in (1, 2, 3) for p in ("proximal", "distal")}


def _scene(name: str, **kwargs):
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=name, **kwargs)
    return builder, scene


def _properties(scene, geometry):
    return scene.scene_graph.model_inspector().GetProximityProperties(geometry)


def _name(scene, geometry) -> str:
    return scene.scene_graph.model_inspector().GetName(geometry).split("::")[-1]


def test_default_plant_config_is_sap_hydroelastic_with_fallback_polygons():
    config = default_plant_config()
    assert config.discrete_contact_approximation == "sap"
    assert config.contact_model == "hydroelastic_with_fallback"
    assert config.contact_surface_representation == "polygon"
    assert DEFAULT_HAND_CONTACT == "point"


@pytest.mark.parametrize("name", sorted(SCENES))
def test_default_pads_are_point_contact_with_the_models_material(name):
    _, scene = _scene(name)
    assert scene.hand_contact == HAND_CONTACTS["point"]
    pads = hand_pad_geometries(scene.plant, scene.scene_graph, scene.hand)
    inspector = scene.scene_graph.model_inspector()
    bodies = {scene.plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() for g in pads}
    assert len(pads) == 7 and bodies == PAD_BODIES
    for geometry in pads:
        props = _properties(scene, geometry)
        assert not props.HasGroup("hydroelastic"), _name(scene, geometry)
        friction = props.GetProperty("material", "coulomb_friction")
        assert friction.static_friction() == friction.dynamic_friction() == 1.0
        assert props.GetProperty("material", "point_contact_stiffness") == 2.0e4
        assert props.GetProperty("material", "relaxation_time") == 0.01
    # No hand geometry has a hydroelastic representation, so every hand contact is a point
    # contact under hydroelastic_with_fallback.
    for index in scene.plant.GetBodyIndices(scene.hand):
        for geometry in scene.plant.GetCollisionGeometriesForBody(scene.plant.get_body(index)):
            assert not _properties(scene, geometry).HasGroup("hydroelastic")


@pytest.mark.parametrize("name", sorted(SCENES))
def test_every_object_is_compliant_and_the_table_rigid_hydroelastic(name):
    _, scene = _scene(name)
    assert scene.objects
    for body in scene.objects.values():
        properties = _properties(scene, scene.plant.GetCollisionGeometriesForBody(body)[0])
        assert properties.GetProperty("hydroelastic", "hydroelastic_modulus") == 1.0e7
        assert properties.GetProperty("material", "point_contact_stiffness") == 1.0e5
    table_body = scene.plant.GetBodyByName("table_top", scene.table)
    table = _properties(scene, scene.plant.GetCollisionGeometriesForBody(table_body)[0])
    assert table.HasProperty("hydroelastic", "compliance_type")
    assert not table.HasProperty("hydroelastic", "hydroelastic_modulus")


@pytest.mark.parametrize("name", sorted(SCENES))
def test_hydroelastic_variant_has_compliant_pads_with_the_resolution_hints(name):
    _, scene = _scene(f"{name}_hydroelastic")
    assert scene.hand_contact.pads == "compliant"
    assert scene.scene_file == resolve_scene(name)[0]
    for geometry in hand_pad_geometries(scene.plant, scene.scene_graph, scene.hand):
        props = _properties(scene, geometry)
        assert props.GetProperty("hydroelastic", "hydroelastic_modulus") == 1.0e6
        assert props.GetProperty("hydroelastic", "resolution_hint") == (
            HAND_PAD_RESOLUTION_HINTS[_name(scene, geometry)])
        friction = props.GetProperty("material", "coulomb_friction")
        assert friction.static_friction() == 1.0


def test_scene_names_and_bad_variants():
    names = scene_names()
    for base in SCENES:
        assert base in names and f"{base}_hydroelastic" in names
        assert resolve_scene(f"{base}_hydroelastic")[0] == resolve_scene(base)[0]
    with pytest.raises(InputError, match="_hydroelastic"):
        resolve_scene("book_upright_rubber")
    with pytest.raises(ValueError, match="pads"):
        HandContact(pads="soft")


def test_collision_filters():
    """Pads against the book and the table always collide; the hand's self-collisions are
    filtered only on request; the wrist stack is filtered."""
    for contact in (None, HandContact(filter_hand_self_collisions=True)):
        _, scene = _scene("book_upright", hand_contact=contact)
        plant, inspector = scene.plant, scene.scene_graph.model_inspector()
        book = plant.GetCollisionGeometriesForBody(scene.objects["book"])[0]
        table = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("table_top"))[0]
        for pad in hand_pad_geometries(plant, scene.scene_graph, scene.hand):
            assert not inspector.CollisionFiltered(pad, book)
            assert not inspector.CollisionFiltered(pad, table)

        def geometry(body, plant=plant):
            return plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body))[0]

        fingers = inspector.CollisionFiltered(geometry("bh_finger1_distal"),
                                              geometry("bh_finger3_distal"))
        assert fingers == (contact is not None)
        assert inspector.CollisionFiltered(geometry("bh_base"), geometry("wam_link7"))


def _book_on_finger(scene, context):
    """The book 2 mm into F3's distal pad (in the air, away from the table; its large face
    also overlaps other hand geometries)."""
    plant = scene.plant
    set_robot_configuration(scene, context)
    body = plant.GetBodyByName("bh_finger3_distal", scene.hand)
    pad = plant.GetCollisionGeometriesForBody(body)[0]
    X_WP = plant.EvalBodyPoseInWorld(context, body) @ (
        scene.scene_graph.model_inspector().GetPoseInFrame(pad))
    # The book's -y face 8 mm from the capsule's axis point; its radius is 10 mm.
    plant.SetFreeBodyPose(context, scene.objects["book"],
                          RigidTransform(X_WP.translation() + [0.0, 0.023, 0.0]))


@pytest.mark.parametrize("variant, hand_book", [("", "point"), ("_hydroelastic", "surface")])
def test_contact_kinds_for_the_hand_and_the_table(variant, hand_book):
    builder, scene = _scene(f"book_upright{variant}")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant, scene_graph = scene.plant, scene.scene_graph
    plant_context = plant.GetMyMutableContextFromRoot(context)
    inspector = scene_graph.model_inspector()
    book = plant.GetCollisionGeometriesForBody(scene.objects["book"])[0]
    table = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("table_top"))[0]
    _book_on_finger(scene, plant_context)
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context))
    surfaces, points = query.ComputeContactSurfacesWithFallback(
        HydroelasticContactRepresentation.kPolygon)
    pads = set(hand_pad_geometries(plant, scene_graph, scene.hand))
    kinds = {("surface", s.id_M(), s.id_N()) for s in surfaces}
    kinds |= {("point", p.id_A, p.id_B) for p in points}
    hand_pairs = [(kind, a if b == book else b) for kind, a, b in kinds if book in (a, b)]
    # The book also overlaps non-pad hand geometries (knuckles, housing): point contacts.
    assert all(kind == (hand_book if g in pads else "point") for kind, g in hand_pairs)
    pad_names = {inspector.GetName(g).split("::")[-1] for _, g in hand_pairs if g in pads}
    assert "distal_collision" in pad_names
    # The book resting 1 mm into the table: a hydroelastic patch in every variant.
    set_robot_configuration(scene, plant_context)
    plant.SetFreeBodyPose(plant_context, scene.objects["book"], RigidTransform(
        [0.8, -0.4, scene.table_top_height + 0.12 - 1e-3]))
    surfaces, points = query.ComputeContactSurfacesWithFallback(
        HydroelasticContactRepresentation.kPolygon)
    assert [{s.id_M(), s.id_N()} for s in surfaces] == [{book, table}]
    assert not [p for p in points if book in (p.id_A, p.id_B)]


def test_the_plant_reports_point_pairs_for_point_pads():
    """A 5 ms plant run with the book 2 mm into F3 (no actuation): the plant's
    contact results hold one point pair per touching pad and no hand hydroelastic patch."""
    builder, scene = _scene("book_upright")
    plant = scene.plant
    source = builder.AddSystem(ConstantVectorSource(np.zeros(11)))
    builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    _book_on_finger(scene, context)
    simulator.AdvanceTo(0.005)
    results = plant.get_contact_results_output_port().Eval(context)
    hand = {plant.get_body(b).index() for b in plant.GetBodyIndices(scene.hand)}
    pairs = [results.point_pair_contact_info(i) for i in range(results.num_point_pair_contacts())]
    book = scene.objects["book"].index()
    touching = [p for p in pairs if book in (p.bodyA_index(), p.bodyB_index())
                and (p.bodyA_index() in hand or p.bodyB_index() in hand)]
    assert touching
    assert results.num_hydroelastic_contacts() == 0


@pytest.mark.parametrize("variant", ["book_flat", "book_flat_hydroelastic"])
def test_point_pads_hold_with_three_points_per_finger_link(variant):
    """Point pads get a sphere at each end of every finger link's capsule, with the capsule's
    radius and material and filtered against the whole hand, so a link lying on a face
    touches it at three points; the hydroelastic pads, whose patches already spread the
    contact, get none."""
    from pydrake.geometry import Capsule, Sphere

    _, scene = _scene(variant)
    inspector = scene.scene_graph.model_inspector()
    plant = scene.plant
    ends = {}
    for index in plant.GetBodyIndices(scene.hand):
        for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(index)):
            name = _name(scene, geometry)
            if "_end" in name:
                ends.setdefault(plant.get_body(index).name(), []).append(geometry)
    if variant.endswith("_hydroelastic"):
        assert ends == {}
        return
    finger_links = PAD_BODIES - {"bh_base"}
    assert set(ends) == finger_links
    for body_name, spheres in ends.items():
        body = plant.GetBodyByName(body_name, scene.hand)
        capsule = next(
            g for g in plant.GetCollisionGeometriesForBody(body)
            if isinstance(inspector.GetShape(g), Capsule)
        )
        shape = inspector.GetShape(capsule)
        X_BC = inspector.GetPoseInFrame(capsule)
        centres = sorted(
            float((X_BC.inverse() @ inspector.GetPoseInFrame(g)).translation()[2])
            for g in spheres
        )
        np.testing.assert_allclose(centres, [-shape.length() / 2, shape.length() / 2],
                                   atol=1e-12)
        # They touch what the hand holds, nothing of the hand itself.
        for g in spheres:
            for index in plant.GetBodyIndices(scene.hand):
                for other in plant.GetCollisionGeometriesForBody(plant.get_body(index)):
                    if other != g:
                        assert inspector.CollisionFiltered(g, other), _name(scene, other)
        for g in spheres:
            assert isinstance(inspector.GetShape(g), Sphere)
            assert inspector.GetShape(g).radius() == shape.radius()
            friction = _properties(scene, g).GetProperty("material", "coulomb_friction")
            assert friction.static_friction() == 1.0
            assert _properties(scene, g).GetProperty(
                "material", "point_contact_stiffness") == 2.0e4
