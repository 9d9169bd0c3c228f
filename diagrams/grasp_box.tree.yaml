# The behaviour-tree baseline of grasp_box.yaml (coordinator: behaviour_tree): the stages of
# each grasping skill, the primitives the activation dynamics have on together, in the order
# they switch them on, and the goal-distance thresholds of the stages' postconditions.
# See drake_hds.coordination.behaviour_tree for how the tree is built from them.
#
# A stage: `act`, the primitives its action activates; `done`, those whose g must be below
# `reached` for its postcondition (none for the last stage, which never ends); `slip`, those
# whose p must also stay below the scenario's behaviour_tree.slip_prediction_error (a grasp
# that holds); `keep`, those whose g must stay below `hold` whichever stage runs.
stages:
  Frontal:
  - {name: reach, act: [Pre-Grasp, Fingers-Open], done: [Pre-Grasp, Fingers-Open]}
  - {name: approach, act: [Grasp, Fingers-Open], done: [Grasp]}
  # Grasp's g (the hand's pose relative to the book) tells that the book slides through the
  # squeezing fingers, which keep their force; Top's and Slide-and-Grasp's grasp primitives
  # cannot tell it (their g includes a finger pre-shape, left once the fingers close). It is
  # kept, not reached: with the fingers closed on the book the hand cannot move relative to
  # it, so a grasp re-closed on a book that slid a centimetre in the hand is lifted as it is,
  # not waited on for ever.
  - {name: close, act: [Grasp, Fingers-Close], done: [Fingers-Close], slip: [Fingers-Close],
     keep: [Grasp]}
  - {name: lift, act: [Fingers-Close, Lift]}
  Top:
  - {name: reach, act: [Top-Pre-Grasp], done: [Top-Pre-Grasp]}
  - {name: descend, act: [Top-Grasp], done: [Top-Grasp]}
  - {name: close, act: [Top-Grasp, Fingers-Close], done: [Fingers-Close], slip: [Fingers-Close]}
  - {name: lift, act: [Fingers-Close, Top-Lift]}
  Slide-and-Grasp:
  - {name: approach, act: [Slide-Approach], done: [Slide-Approach]}
  - {name: descend, act: [Slide-Grasp], done: [Slide-Grasp]}
  - {name: close, act: [Slide-Grasp, Fingers-Close], done: [Fingers-Close],
     slip: [Fingers-Close]}
  - {name: push, act: [Fingers-Close, Slide-Push], done: [Slide-Push, Fingers-Close],
     slip: [Fingers-Close]}
  - {name: lift, act: [Fingers-Close, Slide-Lift]}

# g below which a primitive's part of a stage is done, about where the activation dynamics
# move on. Pre-Grasp 3 cm (goal range 15 cm), Fingers-Open 0.085 rad, Grasp 9 mm,
# Fingers-Close: the grasp force reached (g = 0 at 15 N; 0.1 is 1.5 N short at the goal
# posture), Top-Pre-Grasp 1.2 cm, Top-Grasp 7.5 mm, Slide-Approach 9 mm, Slide-Grasp 4 mm (the
# fingertips close low on the book's side faces: closing 1 cm above it, the flat book slips
# out at the lift), Slide-Push 1 cm.
reached:
  Pre-Grasp: 0.2
  Fingers-Open: 0.1
  Grasp: 0.15
  Fingers-Close: 0.1
  Top-Pre-Grasp: 0.3
  Top-Grasp: 0.5
  Slide-Approach: 0.3
  Slide-Grasp: 0.25
  Slide-Push: 0.5

# g below which a done stage stays done while the next stage runs. Pre-Grasp: the grasp pose
# is 6 cm (g = 0.4) from it; Fingers-Close: about half the grasp force with the fingers on the
# book (g = 0.78 without force there, 0.5 closed on nothing); above 1: always (the approach
# primitives' goals are far from the grasp pose, the grasp primitives' own finger pre-shape is
# left when the fingers close, the push is latched).
hold:
  Pre-Grasp: 0.6
  Fingers-Open: 0.3
  Grasp: 0.5
  Fingers-Close: 0.4
  Top-Pre-Grasp: 1.01
  Top-Grasp: 1.01
  Slide-Approach: 1.01
  Slide-Grasp: 1.01
  Slide-Push: 1.01
