# An object pushed out of the arm's reach: the upright book of `undisturbed`, at (0.80, -0.40),
# tipped towards -y during Frontal's reach by a 7 N push at its top edge for 0.15 s from
# t = 1.4 s. It lands flat about 1.09 m from the arm's base axis (its centre 1.14 m from the
# shoulder), beyond the arm's reach of 1.075 m (the WAM's grasp centre at full stretch, as the
# spec's !ReachResponsibility measures it). No skill is then responsible: every skill of Grasp
# Box goes off, the arm returns to its ready posture in the controller's null space, and the
# run ends as `outcome: out_of_reach`.
#
# Every field not given here is the default of drake_hds.scenario.Scenario (the undisturbed
# scenario's values); any can be overridden with --set.
name: out_of_reach
skill_spec: grasp_box.yaml
scene: book_upright
objects:
  book: {position: [0.80, -0.40, 0.87], rpy_deg: [0.0, 0.0, 0.0]}
activation_time: 0.5
duration: 8.0
disturbances:
- {body: book, start: 1.4, duration: 0.15, force: [0.0, -7.0, 0.0], point: [0.0, 0.0, 0.11]}
