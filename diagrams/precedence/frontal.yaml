# The Frontal Grasp Box skill (paper Table I) as precedence relations between its movement
# primitives.  `drake-hds compile diagrams/precedence/frontal.yaml --out frontal.yaml` writes
# its W_i and W_g (with the weights of the paper's Section IV: -4 inhibition, -1.5 for one
# goal, -0.8 each for several) and certifies them by the stage walk of `drake-hds analyse
# skill`; the result is the Frontal of diagrams/grasp_box.yaml.
#
# Relations (keywords in any case; names as in `children`):
#   X starts when A reaches its goal           W_g[X][A] = -1.5
#   X starts when A and B reach their goals    W_g[X][A] = W_g[X][B] = -0.8
#   X stops when Y starts                      W_i[X][Y] = -4
#   X waits while Y runs                       W_i[X][Y] = -4
#   X and Y run together                       no weight; checked: some stage has both on
skill: Frontal
# Neuron order: the rows and columns of W_i and W_g, as in Table I.
children: [Pre-Grasp, Grasp, Fingers-Open, Fingers-Close, Lift]
relations:
  # The sequence: reach, open the hand, grasp, close the fingers, lift.
  - Grasp starts when Pre-Grasp and Fingers-Open reach their goals
  - Fingers-Close starts when Grasp reaches its goal
  - Lift starts when Fingers-Close reaches its goal
  # Each step switches off the ones it replaces.
  - Pre-Grasp stops when Grasp starts
  - Pre-Grasp stops when Fingers-Close starts
  - Fingers-Open stops when Fingers-Close starts
  - Grasp stops when Lift starts
  # Nothing closes or lifts while the hand is still on its way.
  - Fingers-Close waits while Pre-Grasp runs
  - Lift waits while Pre-Grasp runs
  # Concurrency: the hand opens on the way, the arm holds its grasp pose while the fingers
  # close, and the fingers keep squeezing while the arm lifts.
  - Pre-Grasp and Fingers-Open run together
  - Grasp and Fingers-Close run together
  - Fingers-Close and Lift run together
# Every neuron keeps at least this margin (stimulus units) at every stage.
margin: 0.2
tau: [0.15]
