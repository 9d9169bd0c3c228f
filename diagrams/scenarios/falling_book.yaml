# The paper's Fig. 6: the upright book is tipped over during Frontal's reach. A 6 N push at
# its top edge (0.11 m above its centre, towards world +y) for 0.15 s from t = 1.2 s makes it
# fall flat; it slides as it falls and comes to rest about 29 cm from where it stood, within
# the flat-book workspace. The prediction error of Frontal's primitives (their coordinates
# are in the book's frame, which turns as it falls) and its lost responsibility inhibit
# Frontal, and Grasp Box switches to the next best skill for a flat book, Slide-and-Grasp,
# whose goals follow the book to where it now lies.
#
# Every field not given here is the default of drake_hds.scenario.Scenario (the undisturbed
# scenario's values); any can be overridden with --set.
name: falling_book
skill_spec: grasp_box.yaml
scene: book_upright
activation_time: 0.5
duration: 12.0
disturbances:
- {body: book, start: 1.2, duration: 0.15, force: [0.0, 6.0, 0.0], point: [0.0, 0.0, 0.11]}
