# The paper's Fig. 5: an undisturbed grasp of the book standing upright in front of the robot.
# The Grasp Box skill is activated at t = 0.5 s; which grasping skill runs, and the order of its
# movement primitives, emerge from the activation dynamics.
#
# Every field can be overridden on the command line, e.g.
#   drake-hds simulate undisturbed --set scene=book_flat --set duration=8
name: undisturbed
skill_spec: grasp_box.yaml
scene: book_upright
activation_time: 0.5
duration: 6.0
# null: the ready posture (drake_hds.robot.POSTURES["ready"]: the hand raised in front of the
# robot, at least 30 cm from the book anywhere in the workspace; the reach is part of the
# skill) and an open hand.
q_arm_start: null
q_hand_start: null
# Where the scene's objects start, by model name; null: the pose the scene gives it.
objects:
  book: {position: null, rpy_deg: null, position_noise: 0.0}
disturbances: []
# A 1 ms plant step. With --set plant_config.time_step=0.002 and
# --set simulator_config.max_step_size=0.002 it runs at the real WAM's 500 Hz for half the
# cost (the controller's hand inertia is scaled to the step, so the fingers squeeze half as
# hard; see Scenario.controller).
plant_config:
  time_step: 0.001
  discrete_contact_approximation: sap
# The MP and AD states: one explicit Euler step per plant step (their fastest time constant
# is 10 ms). For an error-controlled integrator instead, e.g.
#   --set simulator_config="{integration_scheme: runge_kutta3, accuracy: 1e-4, use_error_control: true}"
simulator_config:
  integration_scheme: explicit_euler
  max_step_size: 0.001
  use_error_control: false
# The logged signals every 4 plant steps (a whole number of plant steps).
log_period: 0.004
random_seed: 0
