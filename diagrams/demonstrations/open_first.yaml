# A hand-written timeline of Frontal (diagrams/grasp_box.yaml) in another order than
# Table I's: the hand opens first, and the reach starts only once it is open.
# `drake-hds learn sequence open_first.yaml --spec grasp_box.yaml --skill Frontal --out
# learned.yaml` fits Frontal's W_i, W_g and tau to it (see docs/learning.md).
#
# on / off: when the child's activation crosses 0.6 upwards / 0.4 downwards [s];
# goal: when it reaches its goal (default its off; a child without off is on to the end).
skill: Frontal
activation_time: 0.0
children:
  Fingers-Open:  {on: 0.1, goal: 0.6, off: 3.1}
  Pre-Grasp:     {on: 0.75, goal: 1.8, off: 2.1}
  Grasp:         {on: 1.95, goal: 2.8, off: 3.8}
  Fingers-Close: {on: 2.95, goal: 3.5}
  Lift:          {on: 3.65}
