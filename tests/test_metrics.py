"""Run metrics (drake_hds.outputs.metrics) on signals written out by hand."""

import numpy as np
import pytest

from drake_hds.outputs import metrics

T = np.round(np.arange(0.0, 4.0 + 1e-9, 0.01), 9)


def _step(t_on, t_off=None):
    a = (T >= t_on).astype(float)
    if t_off is not None:
        a[T >= t_off] = 0.0
    return a


def test_reaction_time_is_the_first_change_against_the_undisturbed_reference():
    reference = {"Frontal": _step(0.6), "Grasp": _step(1.9), "Root": _step(0.5)}
    # The push at 1.2 s: Frontal falls at 1.5 s; Grasp's normal onset at 1.9 s is no reaction.
    disturbed = {"Frontal": _step(0.6, 1.5), "Grasp": _step(1.9), "Root": _step(0.5)}
    assert metrics.reaction_time(T, disturbed, 1.2, reference) == pytest.approx(0.3)
    # Nothing differs from the reference (a moved book that Frontal follows): no reaction,
    # where the rise of something that was off would have said 0.7 s.
    assert metrics.reaction_time(T, reference, 1.2, reference) is None
    assert metrics.reaction_time(T, reference, 1.2) == pytest.approx(0.7)
    # A change of up to REACTION_CHANGE is none; the reference may end earlier.
    small = {"Frontal": _step(0.6) * (1 - 0.2 * (T > 1.3))}
    assert metrics.reaction_time(T, small, 1.2, reference) is None
    short = {name: a[:150] for name, a in reference.items()}
    assert metrics.reaction_time(T, disturbed, 1.2, short) is None  # 1.5 s is past its end
    # The same switch 30 ms later is no change; 80 ms later it is one, from 1.95 s: where the
    # reference has been on for the whole REACTION_SHIFT.
    assert metrics.reaction_time(T, {"Grasp": _step(1.93)}, 1.2, reference) is None
    assert metrics.reaction_time(T, {"Grasp": _step(1.98)}, 1.2, reference) == pytest.approx(
        0.75)


def test_reaction_time_is_the_first_rise_of_something_that_was_off():
    activations = {
        "Frontal": _step(0.6, 1.5),   # on before the push: its fall is not a reaction
        "Slide": _step(1.62),         # off at the push, on 0.42 s later
        "Approach": _step(1.9),
        "Root": _step(0.5),
    }
    assert metrics.reaction_time(T, activations, 1.2) == pytest.approx(0.42)
    assert metrics.reaction_time(T, activations, None) is None
    # Nothing comes on after the push: no reaction.
    assert metrics.reaction_time(T, {"Frontal": _step(0.6, 1.5)}, 1.2) is None


def test_regrasp_count_counts_grasp_episodes_after_the_first():
    events = {"Close": {"on": [2.0, 3.3], "off": [3.0]}, "Grasp": {"on": [1.0, 3.2]}}
    assert metrics.regrasp_count(events, ["Close"]) == 1
    assert metrics.regrasp_count({"Close": {"on": [2.0]}}, ["Close"]) == 0
    assert metrics.regrasp_count({"Close": {"on": []}}, ["Close"]) == 0
    # Two grasping primitives (two skills' own): each episode counts.
    assert metrics.regrasp_count({"A": {"on": [1.0]}, "B": {"on": [4.0]}}, ["A", "B"]) == 1


def test_chatter_between_the_event_levels_is_no_event():
    t = np.arange(8) * 0.1
    a = np.array([0.0, 0.55, 0.45, 0.7, 0.5, 0.45, 0.3, 0.65])
    assert metrics.activation_events(t, {"X": a}) == {"X": {"on": [0.3, 0.7], "off": [0.6]}}
    assert metrics.activation_events(t[:2], {"X": np.array([0.9, 0.1])})["X"] == {
        "on": [], "off": [0.1]}


def test_reentry_count_counts_re_entries_of_a_sequence():
    on = {"Grasp": [1.0, 3.2], "Close": [2.0, 3.3], "Lift": [2.6], "Other": [0.5]}
    events = {name: {"on": times, "off": []} for name, times in on.items()}
    sequences = {"Frontal": ["Grasp", "Close", "Lift"], "Top": ["Close", "Lift"]}
    # Grasp at 3.2 and Close at 3.3 come on after Lift (2.6): two re-entries, Close's counted
    # once though it re-enters both sequences.
    assert metrics.reentry_count(events, sequences) == 2
    events["Grasp"]["on"] = [1.0]
    events["Close"]["on"] = [2.0]
    assert metrics.reentry_count(events, sequences) == 0
    # The order is the events', not the children list's: Open, listed after Grasp, comes on
    # first; a child that flickers before any later stage started is no re-entry either.
    events = {"Grasp": {"on": [1.0]}, "Open": {"on": [0.8, 0.9]}, "Lift": {"on": []}}
    assert metrics.reentry_count(events, {"S": ["Grasp", "Open", "Lift"]}) == 0


def test_lift_drop_and_left_table_from_the_height():
    lifted = np.clip((T - 3.0) * 0.4, 0.0, None)  # above 1 cm from 3.025 s
    assert metrics.lift_time(T, lifted) == pytest.approx(3.03)
    assert not metrics.dropped(T, lifted)
    dropped = np.where(T < 3.5, np.clip((T - 3.0) * 0.4, 0.0, None), 0.0)
    assert metrics.dropped(T, dropped) and metrics.lift_time(T, dropped) is None
    fell = np.where(T < 2.0, 0.0, -0.75)
    assert metrics.left_table_time(T, fell) == pytest.approx(2.0)
    assert metrics.left_table_time(T, lifted) is None


def test_completed_skill_is_the_most_active_finished_one():
    a = {"Frontal": 0.2, "Top": 0.9, "Slide": 0.95}
    g = {"Frontal": 0.0, "Top": 0.1, "Slide": 0.5}
    assert metrics.completed_skill(a, a, g) == "Top"
    assert metrics.completed_skill(["Frontal"], a, g) is None


def test_max_torque_jump_is_the_largest_step_change_near_a_switch():
    t = np.arange(0.0, 1.0, 0.001)
    torques = np.zeros((2, t.size))
    torques[0, t >= 0.3] = 2.0          # a 2 N m step at 0.3 s (at a switch)
    torques[1, t >= 0.7] = -5.0         # a larger step at 0.7 s, far from any switch
    torques[1] += 0.01 * np.sin(40 * t)  # and a smooth variation everywhere
    assert metrics.max_torque_jump(t, torques, [0.32]) == pytest.approx(2.0, abs=1e-3)
    assert metrics.max_torque_jump(t, torques, [0.32, 0.65]) == pytest.approx(5.0, abs=1e-3)
    # Away from both steps only the smooth variation, 0.01 * 40 * 1 ms per step at most.
    assert metrics.max_torque_jump(t, torques, [0.5]) <= 4.1e-4
    assert metrics.max_torque_jump(t, torques, []) is None
    assert metrics.max_torque_jump(t, torques, [5.0]) is None


def test_rms_jerk_of_a_known_motion():
    """v = (sin w t, 0, t^2): jerk (-w^2 sin w t, 0, 2); its RMS over whole periods is
    sqrt(w^4 / 2 + 4)."""
    t = np.arange(0.0, 2 * np.pi, 1e-4)
    w = 3.0
    v = np.stack([np.sin(w * t), np.zeros_like(t), t**2])
    assert metrics.rms_jerk(t, v) == pytest.approx(np.sqrt(w**4 / 2 + 4), rel=1e-3)
    # Only the samples from ``start`` count: before it the point is at rest.
    v_late = np.where(t >= 1.0, v, 0.0)
    assert metrics.rms_jerk(t, v_late, start=1.0 + 2e-4) == pytest.approx(
        metrics.rms_jerk(t, v, start=1.0 + 2e-4))
    assert metrics.rms_jerk(t[:2], v[:, :2]) is None


def test_event_times_lists_every_on_and_off():
    events = {"A": {"on": [0.5, 2.0], "off": [1.0]}, "B": {"on": [0.7], "off": []}}
    assert metrics.event_times(events) == [0.5, 0.7, 1.0, 2.0]


def test_lifted_means_held_by_the_fingers_where_the_held_load_is_known():
    height = np.where(T >= 3.0, 0.2, 0.0)
    weight = 6.0
    carried = np.where(T >= 2.9, 5.5, 0.0)
    assert metrics.lift_time(T, height, held_load=carried, weight=weight) == pytest.approx(3.0)
    # Carried from 3.5 s only: lifted from then (it rested on the hand, say, before).
    late = np.where(T >= 3.5, 5.5, 0.0)
    assert metrics.lift_time(T, height, held_load=late, weight=weight) == pytest.approx(3.5)
    # Thrown up: high, but nothing carries it.
    assert metrics.lift_time(T, height, held_load=np.zeros_like(T), weight=weight) is None
    # Less than half its weight is no hold.
    assert metrics.lift_time(T, height, held_load=np.full_like(T, 2.9), weight=weight) is None
    with pytest.raises(ValueError, match="weight: expected a weight > 0"):
        metrics.lift_time(T, height, held_load=carried)


@pytest.mark.slow
def test_a_book_thrown_up_by_a_push_is_not_lifted(tmp_path):
    from drake_hds.scenario import load_scenario, run_scenario

    scenario = load_scenario("undisturbed", [
        "activation_time=.inf", "duration=1.5",
        "disturbances=[{start: 0.2, duration: 0.05, force: [0, 0, 60]}]"])
    summary = run_scenario(scenario, out_dir=tmp_path / "out", progress=False, figures=False)
    assert summary["object"] == "book"
    assert summary["lift_time"] is None


def test_the_outcome_names_what_became_of_the_object_in_order():
    def outcome(**kw):
        args = {"diverged": False, "success": False, "left_table": None, "dropped": False}
        return metrics.outcome(**{**args, **kw})

    assert outcome() == "not_finished"
    assert outcome(success=True) == "lifted"
    assert outcome(dropped=True) == "dropped"
    assert outcome(stalled=True) == "stalled"
    # Out of reach and so without progress: the reach is the news.
    assert outcome(out_of_reach=True, stalled=True) == "out_of_reach"
    # Dropped off the table: the fall is the news; a diverged run says nothing else.
    assert outcome(dropped=True, left_table=4.2) == "left_table"
    assert outcome(success=True, diverged=True, left_table=1.0) == "diverged"
    assert metrics.OUTCOMES == ("diverged", "left_table", "lifted", "dropped", "out_of_reach",
                                "stalled", "not_finished")


def test_progress_is_an_event_or_an_active_primitive_coming_nearer_its_goal():
    t = np.arange(0.0, 10.0, 0.01)
    on = (t >= 1.0).astype(float)
    # A primitive on from 1 s whose goal distance falls from 1 to 0 between 1 s and 3 s, then
    # stays: its last progress is the sample where it has come 0.05 nearer for the last time.
    g = np.clip(1.0 - (t - 1.0) / 2.0, 0.0, 1.0)
    events = {"Reach": {"on": [1.0], "off": []}}
    last = metrics.last_progress(t, events, {"Reach": (on, g)})
    assert 2.9 <= last <= 3.0
    assert metrics.stalled(t, events, {"Reach": (on, g)}, start=0.5)
    # The same with the goal distance still falling at the end: no stall.
    slow = np.clip(1.0 - (t - 1.0) / 9.0, 0.0, 1.0)
    assert not metrics.stalled(t, events, {"Reach": (on, slow)}, start=0.5)
    # A goal distance that chatters by less than STALL_PROGRESS is no progress.
    chatter = 0.5 + 0.02 * np.sin(20 * t)
    assert metrics.last_progress(t, events, {"Reach": (on, chatter)}) == 1.0
    # An event within the last STALL_TIME is progress; a primitive that is off makes none.
    assert not metrics.stalled(t, {"Reach": {"on": [8.5], "off": []}}, {}, start=0.5)
    assert metrics.last_progress(t, {}, {"Reach": (np.zeros_like(t), g)}) is None
    assert metrics.stalled(t, {}, {"Reach": (np.zeros_like(t), g)}, start=0.5)
    # A run shorter than STALL_TIME after the root came on cannot have stalled.
    assert not metrics.stalled(t[:200], {}, {}, start=0.5)
