"""The one build of the hierarchy: its state vector, its start state, one output pass and one
update per plant step, and its discrete steps against the continuous equations.
"""


import numpy as np
import pytest
from spec_edits import GATED

from drake_hds.instrument import counting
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
    return built, signals


@pytest.fixture(scope="module", params=["paper", "gated"])
def first_second(request, tmp_path_factory):
    """The undisturbed scenario's first second with the hierarchy stepping with the plant
    (the default) and with its states continuous, integrated by error-controlled RK3 to
    1e-6; ``gated``: with ``gate_children`` in the three sequence skills."""
    overrides = ["predictor.enabled=false", "duration=1.0"]
    if request.param == "gated":
        overrides += GATED
    continuous = overrides + [
        "hierarchy_time_step=0",
        "simulator_config={integration_scheme: runge_kutta3, accuracy: 1e-6, "
        "use_error_control: true, max_step_size: 0.001}"]
    return {"discrete": _run(load_scenario("undisturbed", overrides)),
            "continuous": _run(load_scenario("undisturbed", continuous))}


def test_the_discrete_hierarchy_follows_the_continuous_equations(first_second):
    """On the undisturbed scenario's first second (the root activation at 0.5 s, Frontal and
    its first primitives coming on, the arm moving), the hierarchy stepping with the plant
    (exponential-Euler steps of 1 ms) follows the continuous one: every on and off event
    within one logged sample (4 ms), g and r within 0.01, p within 0.03 and the activations
    within 0.06, with and without gated children. The discrete MPs hold their outputs for a
    step, so each is one plant step (1 ms) old: the largest differences fall on the steepest
    part of a neuron's switch (up to 0.052), and in the first 20 ms, where the fingers settle
    at a rate of g of up to 30/s, g is within 0.04."""
    (built, discrete), (_, continuous) = first_second["discrete"], first_second["continuous"]
    t = discrete["t"]
    np.testing.assert_array_equal(t, continuous["t"])
    spec = built.spec
    names = [*spec.primitives, *spec.skills]
    settled = t >= 0.02
    on = 0
    for name in names:
        for kind, atol in (("activation", 0.06), ("g", 0.01), ("r", 0.01), ("p", 0.03)):
            key = f"{name}.{kind}"
            np.testing.assert_allclose(discrete[key][settled], continuous[key][settled],
                                       rtol=0, atol=atol, err_msg=key)
            np.testing.assert_allclose(discrete[key], continuous[key], rtol=0,
                                       atol=max(atol, 0.04), err_msg=key)
        a, b = discrete[f"{name}.activation"] > 0.5, continuous[f"{name}.activation"] > 0.5
        switches, reference = np.flatnonzero(np.diff(a)), np.flatnonzero(np.diff(b))
        assert len(switches) == len(reference), name
        assert np.all(np.abs(switches - reference) <= 1), (name, switches, reference)
        on += a.any()
    assert on >= 4  # Grasp-Box, Frontal, Pre-Grasp and Fingers-Open
    # The arm's path within 0.01 rad (about 15 ms of its motion at the end of the second:
    # a step held at each level adds up to a few ms on each switch).
    nq = built.scene.plant.num_positions()
    np.testing.assert_allclose(discrete["plant.state"][:nq], continuous["plant.state"][:nq],
                               rtol=0, atol=1e-2)
    # Pre-Grasp (Frontal's first child, no other parent) gets Frontal's child activation,
    # f(u_0) or a_Frontal f(u_0), and holds it with its command for a step: equal to the
    # activations' tolerance. Ungated, the held child activation is f(u_0) of the state
    # exactly; gated, it takes a_Frontal of the step before.
    np.testing.assert_allclose(discrete["Pre-Grasp.activation"],
                               discrete["Frontal.child_activation"][0], rtol=0, atol=0.06)
    f = 1.0 / (1.0 + np.exp(-spec.skills["Frontal"].beta * discrete["Frontal.potential"][0]))
    if spec.skills["Frontal"].gate_children:
        np.testing.assert_allclose(discrete["Frontal.child_activation"][0],
                                   discrete["Frontal.activation"] * f, rtol=0, atol=0.06)
    else:
        np.testing.assert_allclose(discrete["Frontal.child_activation"][0], f, rtol=1e-12,
                                   atol=1e-15)
    # Something happened: the root came on, Frontal rose and the hand moved.
    assert discrete[f"{spec.root}.activation"][-1] == 1.0
    assert discrete["Frontal.activation"].max() > 0.5
    assert discrete["Pre-Grasp.activation"].max() > 0.5
    assert np.abs(discrete["plant.state"][:, -1] - discrete["plant.state"][:, 0]).max() > 0.05


def test_one_output_pass_and_one_update_per_plant_step():
    """Over 100 plant steps (the root on, Frontal's reach under way, the predictor off), every
    MP, AD, the task kinematics and the controller compute each output they are read for
    once per step and update once per step: the plant's step and the hierarchy's read one
    context. An MP's update computes its command and signals too, and an AD's its child
    activation, held in discrete state: no callback reads them."""
    scenario = load_scenario("undisturbed", ["predictor.enabled=false", "duration=2.0"])
    with counting() as counts:
        built = build_scenario_diagram(scenario, log_signals=False)
    simulator = make_simulator(built)
    initialize_context(scenario, built.scene, simulator.get_mutable_context())
    simulator.Initialize()
    simulator.AdvanceTo(0.9)
    counts.reset()
    simulator.AdvanceTo(1.0)
    steps = 100
    hierarchy = built.hierarchy
    systems = counts.by_system()

    def calls(kind, name):
        """The callbacks of one system that ran in the 100 steps: label -> calls."""
        return {label: n for label, n in systems[(kind, name)].items() if n}

    for name in hierarchy.primitives:
        assert calls("MovementPrimitive", name) == {"update": steps}, name
    for name in hierarchy.skills:
        # The root's signals go to no parent.
        expected = {"update": steps}
        if name != hierarchy.spec.root:
            expected["signals"] = steps
        assert calls("ActivationDynamics", name) == expected, name
    assert calls("TaskKinematics", "task_kinematics") == {
        "kinematics": steps, "task_states": steps, "next_task_states": steps,
        "jacobians": steps}
    assert calls("MergedTaskSpaceInverseDynamics", "task_space_controller") == {
        "actuation": steps}
    assert calls("BodySituation", "situation") == {"situation": steps}
    assert calls("GraspForceSensor", "book::book.grasp") == {"grasp": steps}
    # Nothing else of the project's runs in the loop.
    assert {kind for kind, _ in systems} == {
        "MovementPrimitive", "ActivationDynamics", "TaskKinematics",
        "MergedTaskSpaceInverseDynamics", "BodySituation", "GraspForceSensor"}


def test_state_vector_layout_and_round_trip():
    scenario = load_scenario("undisturbed")
    built = build_scenario_diagram(scenario, log_signals=False)
    hierarchy = built.hierarchy
    assert isinstance(hierarchy, SkillHierarchyDiagram)
    context = built.diagram.CreateDefaultContext()
    initialize_context(scenario, built.scene, context)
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
        own = system.GetMyContextFromRoot(context).get_discrete_state(0).CopyToVector()
        np.testing.assert_array_equal(own, x[block.start : block.start + block.size])
    # The held outputs follow the states set: each AD's child activation is f(u).
    for name, ad in hierarchy.ad_systems.items():
        u = ad.GetStateVector(ad.GetMyContextFromRoot(context))[: ad.num_neurons]
        f = 1.0 / (1.0 + np.exp(-hierarchy.spec.skills[name].beta * u))
        np.testing.assert_allclose(
            ad.get_child_activation_output_port().Eval(ad.GetMyContextFromRoot(context)), f,
            rtol=1e-12, err_msg=name)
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


def test_initial_state_is_what_the_systems_initialise():
    """After Simulator initialisation each MP's block holds y_hat = y of each part (and its
    DS state: a latch at y, the expected force and load at the sensed ones), each AD's block
    rest (u = h, c = 0)."""
    scenario = load_scenario("undisturbed", ["predictor.enabled=false"])
    built = build_scenario_diagram(scenario, log_signals=False)
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    initialize_context(scenario, built.scene, context)
    hierarchy = built.hierarchy
    assert not np.any(hierarchy.GetStateVector(context)[
        [b.start for b in hierarchy.StateLayout() if b.kind == "primitive"]])
    simulator.Initialize()
    x = hierarchy.GetStateVector(context)
    kinematics = hierarchy.kinematics
    states = kinematics.get_task_states_output_port().Eval(
        kinematics.GetMyContextFromRoot(context))
    for block in hierarchy.StateLayout():
        state = x[block.start : block.start + block.size]
        if block.kind == "activation_dynamics":
            entry = hierarchy.spec.skills[block.name]
            n = len(entry.children)
            np.testing.assert_array_equal(state, np.r_[np.full(n, entry.h), np.zeros(n)])
            continue
        mp = hierarchy.mp_systems[block.name]
        start = 0
        for part, name in zip(mp.parts, hierarchy.primitives[block.name], strict=True):
            k = kinematics.coordinate_index(name)
            y = states[kinematics.task_state_slice(k)][: part.num_y]
            np.testing.assert_allclose(state[start : start + part.num_y], y, rtol=0, atol=0)
            start += part.num_states
        assert start == block.size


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
