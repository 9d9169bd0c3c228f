# The behaviour-tree baseline of can.yaml (coordinator: behaviour_tree): the stages of its
# one grasping skill, Side-Wrap, the primitives the activation dynamics have on together, in
# the order they switch them on (Table I, as Frontal's in grasp_box.tree.yaml), and the
# goal-distance thresholds of the stages' postconditions.  See
# drake_hds.coordination.behaviour_tree for how the tree is built from them.
#
# A stage: `act`, the primitives its action activates; `done`, those whose g must be below
# `reached` for its postcondition (none for the last stage, which never ends); `slip`, those
# whose p must also stay below the scenario's behaviour_tree.slip_prediction_error (a grasp
# that holds); `keep`, those whose g must stay below `hold` whichever stage runs.
stages:
  Side-Wrap:
  - {name: reach, act: [Pre-Grasp, Fingers-Open], done: [Pre-Grasp, Fingers-Open]}
  - {name: approach, act: [Grasp, Fingers-Open], done: [Grasp]}
  # Grasp's g (the hand's position relative to the can) is kept, not reached, while the
  # fingers close: they pull the can about a centimetre onto the knuckles, and a grasp that
  # holds the can so is lifted as it is, not waited on for ever.
  - {name: close, act: [Grasp, Fingers-Close], done: [Fingers-Close], slip: [Fingers-Close],
     keep: [Grasp]}
  - {name: lift, act: [Fingers-Close, Lift]}

# g below which a primitive's part of a stage is done, about where the activation dynamics
# move on: Pre-Grasp 3 cm (goal range 15 cm), Fingers-Open 0.085 rad, Grasp 9 mm (goal range
# 6 cm), Fingers-Close the grasp force reached (g = 0 at 15 N; 0.1 is 1.5 N short at the goal
# posture).
reached:
  Pre-Grasp: 0.2
  Fingers-Open: 0.1
  Grasp: 0.15
  Fingers-Close: 0.1

# g below which a done stage stays done while the next stage runs.  Pre-Grasp: above 1,
# always: the grasp position is 11.8 cm from the pre-grasp (g = 0.79, where Frontal's is 6 cm,
# g = 0.4), so a hold below 0.79 would send the approaching hand back to the reach; the reach
# is still re-entered when the approach is not running (a can lost from the lifted hand:
# then `reached` applies).  Grasp: 3 cm (the closing fingers pull the can 1-2 cm);
# Fingers-Close: about half the grasp force.
hold:
  Pre-Grasp: 1.01
  Fingers-Open: 0.3
  Grasp: 0.5
  Fingers-Close: 0.4
