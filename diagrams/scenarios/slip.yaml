# Adaptation within the sequence (paper Section IV-B): the book slips from the closed hand
# during Lift. From t = 3.35 s, just after Lift came on and the book left the table, the
# finger pads lose their grip (Coulomb friction 0.05 instead of the pads' own, as if oiled)
# for 1.5 s: the book slides down through the still-squeezing fingers back onto the table.
# The load the fingers held is gone, so Fingers-Close's prediction error becomes large and
# inhibits it (where the book had barely left the table, once the rising hand's fingers close
# on nothing past its top); the sequence re-enters at an earlier point (Pre-Grasp and
# Fingers-Open, then Grasp and Fingers-Close again), and once the pads' friction is back the
# re-grasp lifts the book.
#
# Every field not given here is the default of drake_hds.scenario.Scenario (the undisturbed
# scenario's values); any can be overridden with --set, e.g. a slip 0.2 s later:
#   --set disturbances.0.start=3.55
name: slip
skill_spec: grasp_box.yaml
scene: book_upright
activation_time: 0.5
duration: 10.0
disturbances:
- !FrictionChange {model: hand, body: '', start: 3.35, duration: 1.5, mu: 0.05}
