# A side wrap grasp of an upright can (diagrams/can.yaml, models/scene/can.sdf): the skill of
# docs/can.md, written as data only.  The Grasp-Can skill is activated at t = 0.5 s; the
# order of its movement primitives emerges from its activation dynamics (paper Table I).
#
# Every field not given here is the default of drake_hds.scenario.Scenario (the undisturbed
# scenario's values: the ready posture, an open hand, a 1 ms SAP plant step, the predictor
# on); any can be overridden with --set, e.g. another place for the can:
#   drake-hds simulate can --set 'objects.can.position=[0.75, -0.3, 0.81]'
# (its centre: z 0.81 stands it on the table top, 0.75 + half its 0.12 m height; its yaw
# does not matter), or the behaviour-tree baseline: --set coordinator=behaviour_tree.
name: can
skill_spec: can.yaml
scene: can_upright
activation_time: 0.5
# The lift comes at about 3 s (docs/can.md); 6 s leaves it held for about 3 s.
duration: 6.0
# null: the scene's pose, (0.8, -0.4, 0.81).
objects:
  can: {position: null, rpy_deg: null, position_noise: 0.0}
