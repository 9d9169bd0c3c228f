# The slip of `slip`, timed by the run rather than the clock: the finger pads lose their grip
# (Coulomb friction 0.05) for 1.5 s from 0.2 s after Lift first came on, whenever the
# coordinator lifts. The activation dynamics lift at 3.15 s, so for them this is `slip`'s
# slip at 3.35 s; a behaviour tree, which lifts sooner, meets it in the same phase of its
# lift, not from higher up. The summary's disturbance_time says when it happened.
#
# Every field not given here is the default of drake_hds.scenario.Scenario (the undisturbed
# scenario's values); any can be overridden with --set, e.g. a slip 0.4 s into the lift:
#   --set disturbances.0.start=0.4
name: slip_after_lift
skill_spec: grasp_box.yaml
scene: book_upright
activation_time: 0.5
duration: 10.0
disturbances:
- !FrictionChange {model: hand, body: '', after: Lift, start: 0.2, duration: 1.5, mu: 0.05}
