"""The behaviour-tree coordinator: its decisions on synthetic (g, r, p), its activations in
Drake (switch and ramp), the skills a predicted cost blocks, its config errors, and
end-to-end grasps through drake-hds simulate (undisturbed; the obstacle, with the
predictor)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hds.coordination import BehaviourTree, BehaviourTreeConfig, BehaviourTreeCoordinator
from drake_hds.coordination.behaviour_tree import blend
from drake_hds.errors import InputError
from drake_hds.scenario import DIAGRAMS_DIR, load_scenario
from drake_hds.skills import load_skill_spec

SPEC = load_skill_spec(DIAGRAMS_DIR / "grasp_box.yaml")

FRONTAL = {"Pre-Grasp", "Grasp", "Fingers-Open", "Lift"}
SLIDE = {"Slide-Approach", "Slide-Grasp", "Slide-Push", "Slide-Lift"}


def situation(book="upright", **signals):
    """Every primitive's (g, r, p): far from its goal, no prediction error; r as the spec's
    responsibility models give them for an upright or a flat book (Top's 0.85 either way);
    keyword arguments (underscores for dashes) override single primitives."""
    table = {}
    for name in SPEC.primitives:
        r = 1.0
        if name in FRONTAL:
            r = 1.0 if book == "upright" else 0.0 if book == "flat" else 0.2
        elif name in SLIDE:
            r = 0.0 if book == "upright" else 1.0 if book == "flat" else 0.2
        elif name.startswith("Top-") and name != "Top-Lift":
            r = 0.85
        table[name] = (1.0, r, 0.0)
    for key, value in signals.items():
        table[key.replace("_", "-")] = value
    return table


def pairs(skill, *children):
    return {(skill, c) for c in children}


@pytest.fixture
def tree():
    return BehaviourTree(SPEC)


def test_root_off_activates_nothing(tree):
    decision = tree.tick(situation(), root=0.0)
    assert decision.targets == frozenset() and decision.skill is None


@pytest.mark.parametrize("book, skill, stage, children", [
    ("upright", "Frontal", "reach", ("Pre-Grasp", "Fingers-Open")),
    ("flat", "Slide-and-Grasp", "approach", ("Slide-Approach",)),
    # Neither specialist responsible (a book on its way down): Top's constant 0.85.
    ("tipping", "Top", "reach", ("Top-Pre-Grasp",)),
])
def test_the_most_responsible_skill_starts_its_first_stage(tree, book, skill, stage, children):
    decision = tree.tick(situation(book))
    assert decision.skill == skill
    assert decision.stage(skill) == stage
    assert decision.targets == pairs(skill, *children)


def test_frontal_stages_follow_the_goal_distances(tree):
    at_pre = dict(Pre_Grasp=(0.1, 1.0, 0.0), Fingers_Open=(0.05, 1.0, 0.0))
    d = tree.tick(situation(**at_pre))
    assert d.stage("Frontal") == "approach"
    assert d.targets == pairs("Frontal", "Grasp", "Fingers-Open")
    # Moving in: the hand leaves the pre-grasp pose (g 0.4), which the running approach
    # tolerates (hold 0.6) and a fresh tick does not (reached 0.2).
    moving = situation(Pre_Grasp=(0.4, 1.0, 0.0), Fingers_Open=(0.05, 1.0, 0.0))
    assert tree.tick(moving, running=d.targets).stage("Frontal") == "approach"
    assert tree.tick(moving).stage("Frontal") == "reach"
    at_grasp = situation(Pre_Grasp=(0.4, 1.0, 0.0), Fingers_Open=(0.05, 1.0, 0.0),
                         Grasp=(0.1, 1.0, 0.0))
    d = tree.tick(at_grasp, running=d.targets)
    assert d.stage("Frontal") == "close"
    assert d.targets == pairs("Frontal", "Grasp", "Fingers-Close")
    held = dict(at_grasp, **{"Fingers-Close": (0.0, 1.0, 0.28)})
    d = tree.tick(held, running=d.targets)
    assert d.stage("Frontal") == "lift"
    # Fingers-Close keeps squeezing while Lift lifts.
    assert d.targets == pairs("Frontal", "Fingers-Close", "Lift")


def test_a_slip_re_enters_the_close_or_the_reach(tree):
    lifting = pairs("Frontal", "Fingers-Close", "Lift")
    holding = situation(Grasp=(0.05, 1.0, 0.0), **{"Fingers-Close": (0.0, 1.0, 0.28)})
    assert tree.tick(holding, running=lifting).stage("Frontal") == "lift"
    # A short force drop (g 0.3) is within the hold while the lift runs.
    sagging = dict(holding, **{"Fingers-Close": (0.3, 1.0, 0.3)})
    assert tree.tick(sagging, running=lifting).stage("Frontal") == "lift"
    # The book slips in the hand (p high), the hand still at the grasp pose: close again.
    slipping = dict(holding, **{"Fingers-Close": (0.2, 1.0, 0.9)})
    d = tree.tick(slipping, running=lifting)
    assert d.stage("Frontal") == "close"
    assert d.targets == pairs("Frontal", "Grasp", "Fingers-Close")
    # The book slides down through the squeezing fingers: the force is there, but the hand
    # is no longer at the grasp pose on the book (Grasp's g beyond its hold).
    sliding = dict(holding, Grasp=(0.8, 1.0, 0.0), **{"Pre-Grasp": (0.7, 1.0, 0.0)})
    d = tree.tick(sliding, running=lifting)
    assert d.stage("Frontal") == "reach"
    # The book fell away (force lost, the hand far from the grasp and pre-grasp poses):
    # re-open and reach again.
    dropped = situation(**{"Fingers-Close": (0.5, 1.0, 0.2)})
    d = tree.tick(dropped, running=lifting)
    assert d.stage("Frontal") == "reach"
    assert d.targets == pairs("Frontal", "Pre-Grasp", "Fingers-Open")


def test_a_slip_counts_once_the_prediction_error_has_stayed_high_for_slip_time(tree):
    lifting = pairs("Frontal", "Fingers-Close", "Lift")
    slipping = situation(Grasp=(0.05, 1.0, 0.0), **{"Fingers-Close": (0.2, 1.0, 0.9)})
    # The Drake system counts the ticks and passes the primitives that have slipped long
    # enough; none yet: the lift goes on.
    assert tree.tick(slipping, running=lifting, slipping=[]).stage("Frontal") == "lift"
    assert tree.tick(slipping, running=lifting,
                     slipping=["Fingers-Close"]).stage("Frontal") == "close"


def fix_signals(system, context, table):
    """Fixes every primitive's (g, r, p) input from ``table`` (name -> (g, r, p))."""
    for name in SPEC.primitives:
        system.get_primitive_signals_input_port(name).FixValue(context, table[name])


@pytest.mark.parametrize("slip_time, ticks_in_lift", [(0.0, 0), (0.06, 3)])
def test_the_drake_system_debounces_the_slip(slip_time, ticks_in_lift):
    config = BehaviourTreeConfig(slip_time=slip_time)
    system = BehaviourTreeCoordinator(SPEC, list(SPEC.primitives), config)
    context = system.CreateDefaultContext()
    holding = situation(Grasp=(0.05, 1.0, 0.0), **{"Fingers-Close": (0.0, 1.0, 0.3)})
    fix_signals(system, context, holding)
    system.get_root_activation_input_port().FixValue(context, [1.0])
    simulator = Simulator(system, context)
    lift = system.get_pair_output_port("Frontal", "Lift")
    simulator.AdvanceTo(0.01)  # the tick at 0: the grasp is done, the lift runs
    assert lift.Eval(context)[0] == 1.0
    # From the tick at 0.02 on, p is above slip_prediction_error at every tick.
    slipping = dict(holding, **{"Fingers-Close": (0.2, 1.0, 0.9)})
    fix_signals(system, context, slipping)
    for k in range(1, 6):
        simulator.AdvanceTo(0.02 * k + 0.01)
        expected = 1.0 if k <= ticks_in_lift else 0.0
        assert lift.Eval(context)[0] == expected, (slip_time, k)
    # With p back below the threshold the grasp holds again, and the lift resumes.
    fix_signals(system, context, holding)
    simulator.AdvanceTo(0.13)
    assert lift.Eval(context)[0] == 1.0


def test_a_re_closed_grasp_on_a_book_that_slid_in_the_hand_is_lifted(tree):
    # After a slip the fingers close again on the book 1.7 cm from the grasp pose (Grasp g
    # 0.29): with the book between the fingers the hand cannot get closer, so the close is
    # done once the force holds, while the hand is within Grasp's hold.
    closing = pairs("Frontal", "Grasp", "Fingers-Close")
    re_closed = situation(Pre_Grasp=(0.7, 1.0, 0.0), Grasp=(0.29, 1.0, 0.0),
                          **{"Fingers-Close": (0.0, 1.0, 0.285)})
    d = tree.tick(re_closed, running=closing)
    assert d.stage("Frontal") == "lift"
    # Beyond the hold the hand is not at the book: back to the reach.
    off = dict(re_closed, Grasp=(0.6, 1.0, 0.0))
    assert tree.tick(off, running=closing).stage("Frontal") == "reach"


def test_slide_and_grasp_pushes_then_lifts_holding_the_book(tree):
    grasped = situation("flat", Slide_Grasp=(1.0, 1.0, 0.0),
                        **{"Fingers-Close": (0.0, 1.0, 0.3)})
    # Slide-Grasp's finger pre-shape is left when the fingers close (g 1): the close stage
    # that runs keeps the descend done.
    closing = pairs("Slide-and-Grasp", "Slide-Grasp", "Fingers-Close")
    d = tree.tick(grasped, running=closing)
    assert d.stage("Slide-and-Grasp") == "push"
    assert d.targets == pairs("Slide-and-Grasp", "Fingers-Close", "Slide-Push")
    pushed = dict(grasped, **{"Slide-Push": (0.4, 1.0, 0.0)})
    d = tree.tick(pushed, running=d.targets)
    assert d.targets == pairs("Slide-and-Grasp", "Fingers-Close", "Slide-Lift")
    # The push is latched: once off, its g is 1, and the running lift keeps it done.
    after = dict(grasped, **{"Slide-Push": (1.0, 1.0, 0.0)})
    assert tree.tick(after, running=d.targets).stage("Slide-and-Grasp") == "lift"


def test_the_selector_switches_on_responsibility_with_hysteresis(tree):
    frontal = pairs("Frontal", "Pre-Grasp", "Fingers-Open")
    # Frontal's responsibility falls below Top's, but within the margin: Frontal stays.
    falling = situation(**{n: (1.0, 0.8, 0.0) for n in ("Pre-Grasp", "Fingers-Open")})
    assert tree.tick(falling, running=frontal, previous_skill="Frontal").skill == "Frontal"
    # Further down: Top takes over.
    lower = situation(**{n: (1.0, 0.7, 0.0) for n in ("Pre-Grasp", "Fingers-Open")})
    assert tree.tick(lower, running=frontal, previous_skill="Frontal").skill == "Top"
    # The book lies flat: Slide-and-Grasp wins over the running Top.
    d = tree.tick(situation("flat"), previous_skill="Top")
    assert d.skill == "Slide-and-Grasp"
    assert d.targets == pairs("Slide-and-Grasp", "Slide-Approach")
    # No skill responsible enough: nothing runs.
    nobody = situation("upright", **{n: (1.0, 0.3, 0.0) for n in SPEC.primitives})
    assert tree.tick(nobody).skill is None


def test_blend_ramps_or_switches():
    a, target = np.array([0.0, 1.0, 0.5]), np.array([1.0, 0.0, 1.0])
    np.testing.assert_allclose(blend(a, target, tick_period=0.02, blend_time=0.0), target)
    np.testing.assert_allclose(blend(a, target, tick_period=0.02, blend_time=0.2),
                               [0.1, 0.9, 0.6])


@pytest.mark.parametrize("blend_time, expected", [(0.0, 1.0), (0.2, 0.6)])
def test_the_drake_system_ticks_and_holds_its_activations_in_its_state(blend_time, expected):
    config = BehaviourTreeConfig(blend_time=blend_time)
    system = BehaviourTreeCoordinator(SPEC, list(SPEC.primitives), config)
    context = system.CreateDefaultContext()
    table = situation()
    fix_signals(system, context, table)
    system.get_root_activation_input_port().FixValue(context, [1.0])
    simulator = Simulator(system, context)
    # Ticks at 0, 0.02, ..., 0.1: six.
    simulator.AdvanceTo(0.11)
    port = system.get_pair_output_port("Frontal", "Pre-Grasp")
    assert port.Eval(context)[0] == pytest.approx(expected)
    assert system.get_pair_output_port("Frontal", "Grasp").Eval(context)[0] == 0.0
    assert system.GetOutputPort("Frontal.activation").Eval(context)[0] == pytest.approx(expected)
    np.testing.assert_allclose(
        system.GetOutputPort("Grasp-Box.child_activation").Eval(context), [expected, 0, 0])
    # Outputs depend on the discrete state only (no algebraic loop with the primitives).
    assert not system.HasDirectFeedthrough(0, port.get_index())


@pytest.mark.parametrize("override, message", [
    ("coordinator=trees", "coordinator: expected one of ['activation_dynamics', "
     "'behaviour_tree'], got 'trees'"),
    ("behaviour_tree.tick_period=0.05", "behaviour_tree.tick_period: expected a period in "
     "(0, 0.02] s (at least 50 Hz), got 0.05"),
    ("behaviour_tree.tick_period=0.0125", "behaviour_tree.tick_period: expected a whole "
     "number of plant steps"),
    ("behaviour_tree.blend_time=0.01", "behaviour_tree.blend_time: expected 0 (switch) or a "
     "time >= tick_period (0.02 s), got 0.01"),
    ("behaviour_tree.slip_prediction_error=0", "behaviour_tree.slip_prediction_error: "
     "expected a number in (0, 1], got 0"),
    ("behaviour_tree.slip_time=-0.1", "behaviour_tree.slip_time: expected a time >= 0 s, "
     "got -0.1"),
    ("behaviour_tree.reached.Grasp=-1", "behaviour_tree.reached.Grasp: expected a goal "
     "distance > 0, got -1"),
    ("behaviour_tree.predicted_cost_threshold=1.5", "behaviour_tree.predicted_cost_threshold: "
     "expected a number in (0, 1], got 1.5"),
])
def test_bad_config_is_one_line(override, message):
    overrides = ["coordinator=behaviour_tree", "predictor.enabled=false", override]
    with pytest.raises(InputError) as info:
        load_scenario("undisturbed", overrides)
    text = str(info.value)
    assert "\n" not in text and message in text, text


def test_a_blocked_skill_is_not_eligible(tree):
    """A skill that a predicted cost blocked gives way to the next most responsible."""
    assert tree.tick(situation(), blocked=["Frontal"]).skill == "Top"
    assert tree.tick(situation(), blocked=["Frontal", "Top"]).skill is None
    assert tree.tick(situation("flat"), blocked=["Frontal"]).skill == "Slide-and-Grasp"


def _coordinator_context(period=0.1):
    system = BehaviourTreeCoordinator(SPEC, list(SPEC.primitives), predicted_cost_period=period)
    context = system.CreateDefaultContext()
    table = situation()
    fix_signals(system, context, table)
    system.get_root_activation_input_port().FixValue(context, [1.0])
    return system, context


def test_a_predicted_cost_blocks_the_running_skill_until_the_root_goes_off():
    system, context = _coordinator_context()
    cost = system.get_predicted_cost_input_port()
    cost.FixValue(context, [0.0])
    simulator = Simulator(system, context)
    simulator.AdvanceTo(0.05)  # ticks at 0, 0.02, 0.04: Frontal runs
    assert system.GetOutputPort("Frontal.activation").Eval(context)[0] == 1.0
    assert system.blocked_skills(context) == []
    # The look-ahead of Frontal's flow sees a collision: the next tick blocks Frontal and
    # Top takes over at once.
    cost.FixValue(context, [0.8])
    simulator.AdvanceTo(0.07)
    assert system.blocked_skills(context) == ["Frontal"]
    assert system.GetOutputPort("Top.activation").Eval(context)[0] == 1.0
    assert system.GetOutputPort("Frontal.activation").Eval(context)[0] == 0.0
    assert system.GetOutputPort("Grasp-Box.activation").Eval(context)[0] == 1.0
    # C is still the value the look-ahead of Frontal gave: within one predictor period
    # Top is not blocked by it.
    simulator.AdvanceTo(0.15)
    assert system.blocked_skills(context) == ["Frontal"]
    # The next look-ahead (now of Top's flow) is clear; Frontal stays blocked.
    cost.FixValue(context, [0.0])
    simulator.AdvanceTo(0.31)
    assert system.blocked_skills(context) == ["Frontal"]
    assert system.GetOutputPort("Top.activation").Eval(context)[0] == 1.0
    # A new attempt (root off, then on) unblocks.
    system.get_root_activation_input_port().FixValue(context, [0.0])
    simulator.AdvanceTo(0.35)
    assert system.blocked_skills(context) == []
    # The state output is the discrete state (the predictor copies it).
    np.testing.assert_array_equal(
        system.get_state_output_port().Eval(context),
        context.get_discrete_state_vector().CopyToVector())


def test_an_unconnected_predicted_cost_is_zero():
    system, context = _coordinator_context()
    simulator = Simulator(system, context)
    simulator.AdvanceTo(0.05)
    assert system.blocked_skills(context) == []
    assert system.GetOutputPort("Frontal.activation").Eval(context)[0] == 1.0


def test_the_tree_takes_the_predictor_and_its_period():
    scenario = load_scenario("obstacle", ["coordinator=behaviour_tree"])
    assert scenario.predictor.enabled
    with pytest.raises(ValueError, match=r"predicted_cost_period: expected a period >= 0 s"):
        BehaviourTreeCoordinator(SPEC, list(SPEC.primitives), predicted_cost_period=-1.0)


def test_a_threshold_for_an_unknown_primitive_is_refused():
    config = BehaviourTreeConfig(reached={"Grab": 0.1})
    with pytest.raises(InputError, match=r"^behaviour_tree: reached: expected primitives of "
                       r"the skill spec, got 'Grab'$"):
        BehaviourTree(SPEC, config)


def test_default_coordinator_is_unchanged():
    scenario = load_scenario("undisturbed")
    assert scenario.coordinator == "activation_dynamics"


@pytest.mark.slow
def test_undisturbed_grasp_with_the_behaviour_tree(tmp_path):
    out = tmp_path / "bt"
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "simulate", "undisturbed", "--no-progress",
         "--out", str(out), "--set", "coordinator=behaviour_tree",
         "--set", "predictor.enabled=false"],
        capture_output=True, text=True, check=False, timeout=900,
    )
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] and summary["skill"] == "Frontal"
    assert summary["lift_time"] is not None and summary["regrasp_count"] == 0
    events = summary["events"]
    order = ["Pre-Grasp", "Grasp", "Fingers-Close", "Lift"]
    on = [events[n]["on"][0] for n in order]
    assert on == sorted(on)
    assert events["Fingers-Close"]["off"] == [] and events["Lift"]["off"] == []
    assert (out / "Frontal.png").is_file()


@pytest.mark.slow
def test_the_predictor_turns_the_tree_from_frontal_to_top_before_the_obstacle(tmp_path):
    """Fig. 7 with the tree: the look-ahead runs a copy of the tree; the predicted collision
    blocks Frontal and Top grasps the book over the obstacle without touching it."""
    out = tmp_path / "bt"
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "simulate", "obstacle", "--no-progress",
         "--out", str(out), "--set", "coordinator=behaviour_tree", "--set", "duration=5"],
        capture_output=True, text=True, check=False, timeout=900,
    )
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    # 5 s: the book is lifted, though Top's lift has not reached its goal (no completed
    # skill yet); its events say which skill lifted it.
    assert summary["success"], summary
    assert summary["robot_obstacle_contact"] is None
    assert summary["max_predicted_cost"] >= 0.5
    events = summary["events"]
    assert events["Top-Lift"]["on"] and events["Top"]["off"] == []
    # Frontal ran before the cost was predicted, and never again once blocked.
    assert events["Frontal"]["on"] == [pytest.approx(0.5, abs=0.03)]
    assert events["Frontal"]["off"][0] < events["Top"]["on"][0] + 0.03
    assert events["Grasp"]["on"] == []
