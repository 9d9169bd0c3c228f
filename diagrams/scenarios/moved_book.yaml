# Local adaptation (paper Section IV-A): the upright book is pushed about 9 cm along the table,
# away from the robot, during Frontal's reach. A 5 N push along world +x (the book's width) for
# 0.25 s from t = 1.2 s, 2 cm above its bottom face, so that it slides and does not tip. The
# approach and grasp primitives are defined relative to the book, so their goals move with it:
# Frontal keeps running and grasps the book where it now stands.
#
# Every field not given here is the default of drake_hds.scenario.Scenario (the undisturbed
# scenario's values); any can be overridden with --set, e.g. the push mirrored:
#   --set "disturbances=[{body: book, start: 1.2, duration: 0.25, force: [-5, 0, 0], point: [0, 0, -0.1]}]"
name: moved_book
skill_spec: grasp_box.yaml
scene: book_upright
activation_time: 0.5
duration: 6.0
disturbances:
- {body: book, start: 1.2, duration: 0.25, force: [5.0, 0.0, 0.0], point: [0.0, 0.0, -0.1]}
