# Grasp Can: a side wrap grasp of an upright can (models/scene/can.sdf: a cylinder 6.6 cm in
# diameter, 12 cm tall, 0.35 kg), written as data only, after diagrams/grasp_box.yaml's Frontal
# skill (paper Table I): reach in front of the can, approach it, wrap the three fingers around
# it, lift it.  The worked example of docs/can.md.
#
# Frames ("<model>::<frame>" of the plant): the hand's grasp centre H (hand::bh_grasp_frame:
# +z out of the palm, +y from the F1/F2 side towards F3, the closing direction; 5.5 cm in front
# of the palm surface), the can C (can::can, at its centre, +z along its axis) and the table
# top T (table::table_top, the world's axes).
#
# Which axes.  A cylinder looks the same from every horizontal direction, so its yaw says
# nothing about where to grasp it, and the can's own x axis (what `axes: heading` and
# `axes: frame` turn with) is an arbitrary mark on it: two cans that differ only by a turn
# about their axis must be grasped the same way.  `axes: across` does not help either: its
# hull points (four on each rim, 90 deg apart) make every horizontal extent equal, so which
# one is "narrowest" is a tie decided by the can's yaw.  The positions relative to the can
# are therefore in the world's axes (`axes: world`, origin at the can's centre): the hand
# comes from the robot's side along world +x, whatever the can's yaw.  The orientations are
# relative to the table top (the world's axes: a RelativeOrientation has no `world` axes, and
# the table's frame is the world's): the book's frontal orientation (palm towards +x, F1
# below F2, the fingers closing along the horizontal world y: F3 on the can's -y side, F1 and
# F2 on its +y side) pitched 15 deg palm-down about the world y axis, reference rpy
# [180, -75, 0]: z_H = (0.97, 0, -0.26), x_H = (0.26, 0, 0.97), y_H = (0, -1, 0).  The tilt
# raises the wrist, which sits behind the low grasp (the can is half the book's height):
# with the hand level (rpy [90, -90, 90]) the arm's links 5 to 7 passed 3.0 cm above the
# table top for a can at the far corner of the workspace (0.88, -0.50), inside the
# predictor's 3 cm collision margin, and the predicted cost switched the skill off as the
# lift began; tilted, the predicted cost stays 0 there.
#
# Where the goals are.  No goal says where a scene puts the can:
# - relative to the can (its centre, world axes): Pre-Grasp and Grasp, which must follow it
#   (a can pushed during the reach is grasped where it stands);
# - latched: Lift, 18 cm straight up from where the hand was when Lift came on, and the
#   hand's orientation held (a goal relative to the can would move with the held can);
# - the fingers' joint goals (the hand's own coordinates).
#
# Responsibility (situations read the can's pose, standing in for perception):
# - upright: every orientation part reads the can's up axis (its z axis in the world) and is
#   responsible above 0.7, as Frontal's: a can lying on its side is not this skill's;
# - reach: every hand-position part needs the can's centre within the arm's reach, measured
#   on the arm (!ReachResponsibility: the grasp centre's farthest distance from the shoulder,
#   1.075 m; r falls from 0.99 to 0.01 within 5 cm of it), so no part claims a can that the
#   arm cannot reach.
#
# Table I's weights: Grasp waits for Pre-Grasp's and Fingers-Open's goals (-0.8 each), Close
# for Grasp's (-1.5), Lift for Close's (-1.5); Grasp and Close switch Pre-Grasp off, Close
# switches Fingers-Open off, Lift switches Grasp off.

root: Grasp-Can
# The object the skill takes: the summary's object keys follow it.
target: can

skills:
  # The root is a competition (as Grasp-Box) over one sequence skill, so that a second way of
  # taking the can (from above, say) is one more child and one more row of W_i, and so that
  # the behaviour-tree baseline (a selector over sequence skills) can run it.  Its
  # responsibility and prediction-error terms switch Side-Wrap off when the can falls over
  # (no skill here takes a can lying on its side), and the predicted cost C of the look-ahead
  # enters here (w_c).
  Grasp-Can:
    children: [Side-Wrap]
    aggregation: competition
    W_i: [[3.6]]
    W_g: [[0.0]]
    tau: [0.1]
    h: -1.8
    w0: 3.6
    beta: 5.0
    w_e: 2.0
    # 4, as Grasp Box's: a skill that is on goes off once its responsibility falls below 0.24
    # (with the paper's 1.5 it would stay on at r = 0).
    w_r: 4.0
    w_p: 4.0
    w_c: 4.0

  # Table I.  Order: Pre-Grasp, Grasp, Fingers Open, Fingers Close, Lift.
  Side-Wrap:
    children: [Pre-Grasp, Grasp, Fingers-Open, Fingers-Close, Lift]
    W_i: [[3.6, -4.0, 0.0, -4.0, 0.0],
          [0.0, 3.6, 0.0, 0.0, -4.0],
          [0.0, 0.0, 3.6, -4.0, 0.0],
          [-4.0, 0.0, 0.0, 3.6, 0.0],
          [-4.0, 0.0, 0.0, 0.0, 3.6]]
    W_g: [[0.0, 0.0, 0.0, 0.0, 0.0],
          [-0.8, 0.0, -0.8, 0.0, 0.0],
          [0.0, 0.0, 0.0, 0.0, 0.0],
          [0.0, -1.5, 0.0, 0.0, 0.0],
          [0.0, 0.0, 0.0, -1.5, 0.0]]
    tau: [0.15]
    w_e: 2.0
    w_r: 4.0
    w_p: 4.0
    w_c: 0.0

primitives:
  # Pre-Grasp: the grasp centre 13 cm in front of the can's centre (on the robot's side,
  # world -x), 1 cm above it, the palm towards the can; from the ready posture this is the
  # reach.  The open fingers reach 5.1 cm beyond the grasp centre, so their tips stop 4.6 cm
  # before the can's surface.  Its flow goes around the box where the hand would strike the
  # can (in x the can's radius plus the 3.5 cm by which the knuckles stand in front of the
  # palm towards the grasp centre, plus 0.7 cm; in y the open hand's width; 3 cm above its
  # top):
  # a hand that re-enters Pre-Grasp from above the can (the can slipped out of the lifted
  # hand) first moves back past it, then down.  The hand turns at up to 1.5 rad/s, as
  # Frontal's, so that the wrist does not take the turn before the arm has moved.
  Pre-Grasp:
    parts:
    - name: position
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: can::can, axes: world}
      situation: {body: can::can, signal: position}
      task_gain: 40.0
      primitive: !LinearAttractorConfig
        goal: [-0.13, 0.0, 0.01]
        gain: 5.0
        max_speed: 0.7
        goal_range: 0.15
        avoid: {center: [0.0, 0.0, 0.0], half_extents: [0.075, 0.1, 0.09], influence: 0.03}
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: table::table_top,
         reference_rpy_deg: [180.0, -75.0, 0.0]}
      situation: {body: can::can, signal: up_axis}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 6.0
        max_speed: 1.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.7
          steepness: 15.0
  # Grasp: the hand's front 1 cm before the can's surface, 1 cm above its centre, same
  # orientation.  The front is not the palm (5.5 cm behind the grasp centre) but the
  # knuckles and the proximal joints, 3.5 cm behind it, so the grasp centre stops 1.2 cm
  # before the can's centre (3.3 + 1 - 3.5 cm).  Not closer: the goal follows the can, so a
  # hand pressed on it would push the can along the table and chase it (a first version,
  # with the grasp centre 1.2 cm beyond the can's centre, pushed it 9 cm).  The closing
  # fingers hook their distal links round the can's far side and pull it onto the knuckles.
  # goal_range 6 cm: the fingers start closing (Close waits for g below about 0.65) once the
  # hand is within about 4 cm of the goal.
  Grasp:
    parts:
    - name: position
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: can::can, axes: world}
      situation: {body: can::can, signal: position}
      task_gain: 40.0
      primitive: !LinearAttractorConfig
        goal: [-0.012, 0.0, 0.01]
        gain: 4.0
        max_speed: 0.25
        goal_range: 0.06
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: table::table_top,
         reference_rpy_deg: [180.0, -75.0, 0.0]}
      situation: {body: can::can, signal: up_axis}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 4.0
        max_speed: 1.0
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.7
          steepness: 15.0
  # Lift: the grasp centre 18 cm straight up from where it was when Lift came on (latched in
  # the table frame; the attractor stops a little short under the load, and success needs the
  # can's bottom 10 cm up), the hand's orientation held as it was then.  Task gain raised, as
  # the book's Lift, so that the hand's lag under the can's weight stays small.
  Lift:
    parts:
    - name: position
      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: table::table_top}
      situation: {body: can::can, signal: position}
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.0, 0.18]
        goal_reference: latched
        gain: 4.0
        max_speed: 0.12
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.08}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: table::table_top,
         reference_rpy_deg: [180.0, -75.0, 0.0]}
      situation: {body: can::can, signal: up_axis}
      task_gain: 600.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        goal_reference: latched
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.7
          steepness: 15.0
  # Fingers-Open: the wrap's pre-shape, spread 0 (F1 and F2 side by side, opposite F3), all
  # three proximal joints at 0.8 rad (0 is flat in the palm's plane): the fingertips stand
  # 7.8 cm either side of the palm's axis, wide outside the can's 3.3 cm radius, and the three
  # fingers have the same 0.9 rad to travel to the can, so they reach it together.
  Fingers-Open:
    parts:
    - name: fingers
      coordinate: !JointPositions {}
      primitive: !FingersOpenConfig
        goal: [0.0, 0.8, 0.8, 0.8]
        gain: 6.0
        max_speed: 1.0
        goal_range: 0.85
  # Fingers-Close: the distal links hook round the can's far side at about 1.5 rad (measured:
  # F1 / F2 / F3 stop at 1.55 / 1.6 / 1.43 rad on the held can); the goal 2.2 rad lies beyond,
  # so that the blocked fingers squeeze and pull the can onto the knuckles (F3 at 2.4, just
  # inside its 2.443 rad limit).  At goal with 15 N of grasping force (sum of contact force magnitudes)
  # on the can.  Its prediction error reads the load it holds (the can's 3.4 N weight once
  # lifted): a loss of 1 N makes p = 1 (a can slipping down through the fingers).
  Fingers-Close:
    parts:
    - name: fingers
      coordinate: !JointPositions {}
      task_gain: 40.0
      primitive: !FingersCloseConfig
        grasped_body: can::can
        goal: [0.0, 2.2, 2.2, 2.4]
        gain: 5.0
        max_speed: 6.0
        goal_range: 2.0
        grasp_force: 15.0
        position_weight: 0.5
        load_error_scale: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
