"""The lean hierarchy (one sub-Diagram of SymbolicVectorSystems, TaskKinematics and the merged
controller) runs the same equations as the Python reference hierarchy.

The reference is the flat diagram of Python systems (``hierarchy: python``); both are built
from the same spec by the same scenario code.
"""

import dataclasses

import numpy as np
import pytest
from spec_edits import gated_grasp_box

from drake_hds.scenario import (
    build_scenario_diagram,
    collect_signals,
    initialize_context,
    load_scenario,
    make_simulator,
    simulate,
)
from drake_hds.skills import SkillHierarchyDiagram


def _run(scenario):
    built = build_scenario_diagram(scenario)
    simulator, _, error = simulate(built)
    assert error is None, error
    context = simulator.get_context()
    signals = collect_signals(built, context)
    signals["plant.state"] = built.logs["plant.state"].FindLog(context).data()
    return built, signals


@pytest.fixture(scope="module", params=["paper", "gated"])
def first_second(request, tmp_path_factory):
    """Both hierarchies on the undisturbed scenario's first second; ``gated``: with
    ``gate_children`` in the three sequence skills (Frontal's primitives then get a_Frontal
    f(u_i))."""
    # The reference hierarchy has no predictor; the comparison leaves it out of both.
    overrides = ["predictor.enabled=false"]
    if request.param == "gated":
        overrides.append(f"skill_spec={gated_grasp_box(tmp_path_factory.mktemp('gated'))}")
    scenario = dataclasses.replace(load_scenario("undisturbed", overrides), duration=1.0)
    return {
        kind: _run(dataclasses.replace(scenario, hierarchy=kind)) for kind in ("lean", "python")
    }


def test_lean_and_python_hierarchies_give_the_same_activations(first_second):
    """On the undisturbed scenario's first second (the root activation at 0.5 s, Frontal and
    its first primitives coming on, the arm moving), every activation, g, r and p and the
    plant state agree to 1e-9, with and without gated children."""
    (lean_built, lean), (_, python) = first_second["lean"], first_second["python"]
    np.testing.assert_array_equal(lean["t"], python["t"])
    spec = lean_built.spec
    names = [*spec.primitives, *spec.skills]
    compared = 0
    for name in names:
        for kind in ("activation", "g", "r", "p"):
            key = f"{name}.{kind}"
            np.testing.assert_allclose(lean[key], python[key], rtol=0, atol=1e-9, err_msg=key)
            compared += 1
    assert compared == 4 * len(names)
    for skill in spec.skills:
        for port in ("child_activation", "potential", "cost_inhibition", "stimulus"):
            key = f"{skill}.{port}"
            np.testing.assert_allclose(lean[key], python[key], rtol=0, atol=1e-9, err_msg=key)
    np.testing.assert_allclose(lean["plant.state"], python["plant.state"], rtol=0, atol=1e-9)
    # Pre-Grasp (Frontal's first child, no other parent) gets f(u_0), or a_Frontal f(u_0).
    f, a = lean["Frontal.child_activation"][0], lean["Frontal.activation"]
    expected = a * f if spec.skills["Frontal"].gate_children else f
    np.testing.assert_allclose(lean["Pre-Grasp.activation"], expected, rtol=0, atol=1e-12)
    # The two differ (by about 1e-4: Frontal is nearly on when Pre-Grasp starts) by far more
    # than the tolerance, so the check tells them apart.
    assert np.abs(a * f - f).max() > 1e-6
    # Something happened: the root came on, Frontal rose and the hand moved.
    assert lean[f"{spec.root}.activation"][-1] == 1.0
    assert lean["Frontal.activation"].max() > 0.5
    assert np.abs(lean["plant.state"][:, -1] - lean["plant.state"][:, 0]).max() > 0.05


def test_state_vector_layout_and_round_trip():
    scenario = load_scenario("undisturbed")
    built = build_scenario_diagram(scenario, log_signals=False)
    hierarchy = built.hierarchy
    assert isinstance(hierarchy, SkillHierarchyDiagram)
    context = built.diagram.CreateDefaultContext()
    initialize_context(scenario, built.scene, context)
    hierarchy.InitializeState(context)
    layout = hierarchy.StateLayout()
    assert {b.name for b in layout if b.kind == "activation_dynamics"} == set(hierarchy.skills)
    assert {b.name for b in layout if b.kind == "primitive"} == set(hierarchy.primitives)
    assert sum(b.size for b in layout) == hierarchy.num_states
    x = np.random.default_rng(0).normal(size=hierarchy.num_states)
    hierarchy.SetStateVector(context, x)
    np.testing.assert_array_equal(hierarchy.GetStateVector(context), x)
    sub_context = hierarchy.diagram.GetMyContextFromRoot(context)
    np.testing.assert_array_equal(hierarchy.diagram.GetOutputPort("state").Eval(sub_context), x)
    systems = {**hierarchy.mp_systems, **hierarchy.ad_systems}
    for block in layout:
        system = systems[block.name]
        own = system.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        np.testing.assert_array_equal(own, x[block.start : block.start + block.size])
    with pytest.raises(ValueError, match="expected .* finite numbers"):
        hierarchy.SetStateVector(context, x[:-1])


def test_state_vector_of_a_tree_coordinator_ends_with_the_trees_discrete_state():
    """With the behaviour tree, the state vector (which the predictor copies) holds the MP
    states and then the tree's discrete state: its activations, decisions and blocks."""
    scenario = load_scenario("obstacle", ["coordinator=behaviour_tree"])
    built = build_scenario_diagram(scenario, log_signals=False)
    hierarchy = built.hierarchy
    tree = hierarchy.tree
    layout = hierarchy.StateLayout()
    assert [b.kind for b in layout][-1] == "behaviour_tree"
    assert {b.kind for b in layout[:-1]} == {"primitive"}
    context = built.diagram.CreateDefaultContext()
    initialize_context(scenario, built.scene, context)
    hierarchy.InitializeState(context)
    block = layout[-1]
    x = hierarchy.GetStateVector(context)
    np.testing.assert_array_equal(x[block.start :], 0.0)
    x = np.random.default_rng(1).uniform(size=hierarchy.num_states)
    hierarchy.SetStateVector(context, x)
    np.testing.assert_array_equal(hierarchy.GetStateVector(context), x)
    np.testing.assert_array_equal(
        tree.GetMyContextFromRoot(context).get_discrete_state_vector().CopyToVector(),
        x[block.start :])
    sub_context = hierarchy.diagram.GetMyContextFromRoot(context)
    np.testing.assert_array_equal(hierarchy.diagram.GetOutputPort("state").Eval(sub_context), x)


def test_initial_state_is_what_the_python_systems_initialise():
    """InitializeState sets what the Python MPs' and ADs' initialisation events set."""
    scenario = load_scenario("undisturbed", ["predictor.enabled=false"])
    built = {
        kind: build_scenario_diagram(dataclasses.replace(scenario, hierarchy=kind),
                                     log_signals=False)
        for kind in ("lean", "python")
    }
    lean_sim = make_simulator(built["lean"])
    lean_context = lean_sim.get_mutable_context()
    initialize_context(scenario, built["lean"].scene, lean_context)
    built["lean"].hierarchy.InitializeState(lean_context)
    python_sim = make_simulator(built["python"])
    python_context = python_sim.get_mutable_context()
    initialize_context(scenario, built["python"].scene, python_context)
    python_sim.Initialize()
    reference = built["python"].hierarchy
    # A primitive's block holds its parts' states in order.
    python_systems = {
        **{name: parts for name, parts in reference.primitives.items()},
        **{name: [ad] for name, ad in reference.activation_dynamics.items()},
    }
    x = built["lean"].hierarchy.GetStateVector(lean_context)
    for block in built["lean"].hierarchy.StateLayout():
        expected = np.concatenate([
            system.GetMyContextFromRoot(python_context).get_continuous_state_vector()
            .CopyToVector() for system in python_systems[block.name]
        ])
        np.testing.assert_allclose(
            x[block.start : block.start + block.size], expected,
            rtol=0, atol=1e-12, err_msg=block.name,
        )


@pytest.mark.slow
@pytest.mark.parametrize(
    "time_step, controller_period",
    [(0.001, 0.0), (0.002, 0.0), (0.001, 0.002), (0.002, 0.002)],
    ids=["plant-1ms", "plant-2ms", "plant-1ms-controller-2ms", "plant-2ms-controller-2ms"],
)
def test_grasp_holds_at_each_plant_step_and_controller_period(time_step, controller_period):
    """The undisturbed Frontal grasp succeeds with a 1 or 2 ms plant step and a controller
    evaluated every plant step or sampled at 500 Hz (the hand's virtual inertia scaled with
    the control step, Scenario.controller)."""
    from drake_hds.scenario import summarize

    scenario = load_scenario("undisturbed", [
        f"plant_config.time_step={time_step}", f"simulator_config.max_step_size={time_step}",
        f"controller_period={controller_period}",
        # The steps of the plant and controller are under test; the predictor (whose cost
        # stays 0 here, tests/test_simulate_grasp.py) is left out to keep the suite short.
        "predictor.enabled=false",
    ])
    built = build_scenario_diagram(scenario)
    simulator, wall, error = simulate(built)
    assert error is None, error
    context = simulator.get_context()
    summary = summarize(built, collect_signals(built, context), context, wall_time=wall)
    assert summary["success"], summary
    assert summary["skill"] == "Frontal"
    assert summary["dropped"] is False
