# The paper's Fig. 7: an obstacle blocks the space in front of the upright book. Frontal starts,
# since it has the highest responsibility; the predictor's look-ahead (one second, every
# 0.1 s) sees the reach run into the obstacle, and the predicted cost C inhibits Frontal
# (Eq. 11) before anything touches it. Grasp Box switches to the next best skill for an upright
# book, Top, which grasps the book over the obstacle.
#
# Every field not given here is the default of drake_hds.scenario.Scenario; any can be
# overridden with --set, e.g. --set predictor.enabled=false for the same run without the
# look-ahead, or --set coordinator=behaviour_tree for the behaviour-tree baseline, whose
# look-ahead runs a copy of the tree (the predicted cost blocks Frontal, and Top takes over).
name: obstacle
skill_spec: grasp_box.yaml
scene: book_upright_obstacle
activation_time: 0.5
duration: 9.0
# The scene's pose, written out so that sweeps can vary its coordinates
# (--vary objects.book.position.0=uniform(0.80,0.84)): the book's spine is 5 mm behind the box.
objects:
  book: {position: [0.8, -0.4, 0.87]}
predictor:
  enabled: true
  period: 0.1
  horizon: 1.0
  robot_model: kinematic
