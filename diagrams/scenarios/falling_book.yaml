# The paper's Fig. 6: the upright book is tipped over during Frontal's reach. A 2.5 N push at
# its top edge (0.11 m above its centre, towards world +y) for 0.15 s from t = 1.2 s makes it
# fall flat; it comes to rest about 16 cm from where it stood, within the flat-book workspace.
# The prediction error of Frontal's primitives (their coordinates are in the book's frame,
# which turns as it falls) and its lost responsibility inhibit Frontal, and Grasp Box switches
# to the next best skill for a flat book, Slide-and-Grasp, whose goals follow the book to
# where it now lies.
#
# The book stands at (0.74, -0.28), 6 cm nearer the robot and 12 cm nearer its centre line
# than in `undisturbed`, so that it can be tipped either way: pushed towards -y
# (--set 'disturbances.0.force=[0,-2.5,0]') it lands at y = -0.435, where Slide-and-Grasp
# still takes it. From undisturbed's stand pose, a book tipped towards -y lands 1.06 m from
# the arm's base axis, out of reach.
#
# Every field not given here is the default of drake_hds.scenario.Scenario (the undisturbed
# scenario's values); any can be overridden with --set.
name: falling_book
skill_spec: grasp_box.yaml
scene: book_upright
objects:
  book: {position: [0.74, -0.28, 0.87], rpy_deg: [0.0, 0.0, 0.0]}
activation_time: 0.5
duration: 12.0
disturbances:
- {body: book, start: 1.2, duration: 0.15, force: [0.0, 2.5, 0.0], point: [0.0, 0.0, 0.11]}
