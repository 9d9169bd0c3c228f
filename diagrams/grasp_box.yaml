# The Grasp Box hierarchy of the paper's Fig. 3: a competitive skill over three sequence skills
# (Frontal, Top, Slide-and-Grasp), each an activation dynamics over its movement primitives.
#
# Load with drake_hds.skills.load_skill_spec; build with drake_hds.skills.add_skill_hierarchy.
# Rows and columns of W_i and W_g follow `children`; row i is the neuron that receives.
# The diagonal of W_i is the self-excitation w0 = 3.6 (Section IV); negative entries inhibit.
#
# Frames are named "<model>::<frame>" of the plant: the hand's grasp centre H
# (hand::bh_grasp_frame: +z out of the palm, +y from the F1/F2 side towards F3, the closing
# direction), the book B (book::book, at its centre: x along its 0.17 m width, y along its
# 0.03 m thickness, z along its 0.24 m height; the spine on its -x side) and the table top T
# (table::table_top, the world's axes).
#
# Where the goals are.  No goal here says where a scene puts the book.  Every goal is one of:
# - relative to the book: the approach and grasp primitives, which must follow the book (the
#   paper's "DSS defined on end effector coordinates relative to the object frame").  Frontal's
#   are in the book's own frame, as in the paper: when the book tips over, the hand's pose
#   relative to it turns with it, and that large prediction error inhibits Frontal (Fig. 6).
#   Top's and Slide-and-Grasp's are in its heading frame (axes: heading): z up, x the
#   horizontal direction of the book's x axis, with origin: top at the centre of its top, so
#   that "above the book" means the same for an upright book and for a book lying on either
#   face, turned on the table by any angle.
# - latched (goal_reference: latched): an offset from where the hand was when the primitive
#   came on.  The primitives that move the book with the hand use it: Lift, Top-Lift and
#   Slide-Lift ("18 cm above where the hand was"), Slide-Push ("8 cm towards the robot") and
#   their orientations (hold the hand's orientation).  Once the fingers hold the book, a goal
#   relative to the book would move with the hand and never be reached; in the table frame
#   the goal stays put and the arm holds it against the fingers' squeeze.
# - fixed joint goals for the fingers (the hand's own coordinates).
#
# Responsibility (situations read the book's pose: its up axis, the z axis of B in the world,
# and its position):
# - Frontal is responsible for an upright book (up-axis z above 0.7);
# - Top for the book upright or flat, at 0.85 (its orientation parts' constant
#   responsibility): less than Frontal for the upright book and less than Slide-and-Grasp for
#   the flat one, so it is the next best skill in both cases, yet enough for its own sequence
#   to run (w_e - w_r (1 - r) = 2 - 4 x 0.15 = 1.4 clears the neuron's fold at 1.03);
# - Slide-and-Grasp for a flat book (up-axis z below 0.3);
# - every hand-position primitive also needs the book's centre within the arm's reach
#   (!ReachResponsibility: measured on the arm, the grasp centre's farthest distance from the
#   shoulder, 1.075 m for the WAM; r falls from 0.99 to 0.01 within 5 cm of it; the grasp
#   points lie 3 to 12 cm nearer than the centre; Slide-and-Grasp's parts need it 7 cm
#   nearer, margin 0.07: its push and lift with the wrist low do not reach a flat book more
#   than about 0.95 m from the base axis). A book beyond it is no skill's: with
#   Grasp Box's w_r = 4 every skill goes off, and the arm returns to its ready posture (the
#   controller's null-space posture, see docs/deviations.md).
#
# Shared primitives: Fingers-Close is a child of all three sequence skills, Fingers-Open of
# Frontal (the other skills pre-shape the fingers in their own primitives); a shared
# primitive receives the probabilistic OR of its parents' activations, a = 1 - prod_k (1 - a_k).

root: Grasp-Box
# The object the skill takes: the summary's object keys follow it.
target: book

skills:
  # Competitive skill: mutual inhibition -4, Section IV weights.
  Grasp-Box:
    children: [Frontal, Top, Slide-and-Grasp]
    aggregation: competition
    W_i: [[3.6, -4.0, -4.0],
          [-4.0, 3.6, -4.0],
          [-4.0, -4.0, 3.6]]
    W_g: [[0.0, 0.0, 0.0],
          [0.0, 0.0, 0.0],
          [0.0, 0.0, 0.0]]
    tau: [0.1]
    h: -1.8
    w0: 3.6
    beta: 5.0
    w_e: 2.0
    # 4, not the paper's 1.5: with 1.5 a child that is on stays on when its responsibility
    # drops to 0 (`drake-hds analyse neuron --w-r 1.5`), so a skill whose object has gone
    # out of reach would hold the arm for ever; with 4 it goes off below r = 0.24.
    w_r: 4.0
    w_p: 4.0
    w_c: 4.0

  # Table I of the paper. Order: Pre-Grasp, Grasp, Fingers Open, Fingers Close, Lift.
  Frontal:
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

  # Top grasp, in the spirit of Table I: the hand comes from above the book's top, palm down,
  # the fingertips closing on the side faces of its 0.17 m width, near its top: over the top
  # edge of the upright book, or around the flat one.  The fingers' pre-shape is a part of
  # Top-Pre-Grasp and Top-Grasp, so Fingers-Open is not a child.
  # Order: Top-Pre-Grasp, Top-Grasp, Fingers-Close, Top-Lift.  Each waits for its
  # predecessor's goal (-1.5); Close and Grasp switch Pre-Grasp off, Lift switches Grasp off.
  Top:
    children: [Top-Pre-Grasp, Top-Grasp, Fingers-Close, Top-Lift]
    W_i: [[3.6, -4.0, -4.0, 0.0],
          [0.0, 3.6, 0.0, -4.0],
          [-4.0, 0.0, 3.6, 0.0],
          [-4.0, 0.0, 0.0, 3.6]]
    W_g: [[0.0, 0.0, 0.0, 0.0],
          [-1.5, 0.0, 0.0, 0.0],
          [0.0, -1.5, 0.0, 0.0],
          [0.0, 0.0, -1.5, 0.0]]
    tau: [0.15]
    w_e: 2.0
    w_r: 4.0
    w_p: 4.0
    w_c: 0.0

  # Slide-and-Grasp of the flat book: grasp it from above with a tilted hand (the fingertips on
  # the side faces of its 0.17 m width), slide it 8 cm along the table towards the robot while
  # the fingers hold it (the trailing fingers push its +x face), then lift it.
  # Order: Slide-Approach, Slide-Grasp, Fingers-Close, Slide-Push, Slide-Lift.
  # A chain in the pattern of Table I: each primitive waits for its predecessor's goal
  # (W_g = -1.5) and switches it off (W_i = -4): Grasp and Close switch the approach off, the
  # push switches Grasp off and the lift the push; the approach holds Close, the push and the
  # lift off.  Fingers-Close stays on to the end (nothing inhibits it once the approach is off).
  Slide-and-Grasp:
    children: [Slide-Approach, Slide-Grasp, Fingers-Close, Slide-Push, Slide-Lift]
    W_i: [[3.6, -4.0, -4.0, 0.0, 0.0],
          [0.0, 3.6, 0.0, -4.0, 0.0],
          [-4.0, 0.0, 3.6, 0.0, 0.0],
          [-4.0, 0.0, 0.0, 3.6, -4.0],
          [-4.0, 0.0, 0.0, 0.0, 3.6]]
    W_g: [[0.0, 0.0, 0.0, 0.0, 0.0],
          [-1.5, 0.0, 0.0, 0.0, 0.0],
          [0.0, -1.5, 0.0, 0.0, 0.0],
          [0.0, 0.0, -1.5, 0.0, 0.0],
          [0.0, 0.0, 0.0, -1.5, 0.0]]
    tau: [0.15]
    w_e: 2.0
    w_r: 4.0
    w_p: 4.0
    w_c: 0.0

primitives:
  # ---------------------------------------------------------------- Frontal (upright book)
  # Pre-Grasp: the hand 12 cm in front of the book's centre (6 cm before the spine), palm
  # facing the spine, fingers on both sides of the book's thickness; from the ready posture,
  # this is the reach.  Its flow goes around the box where the hand would strike the book
  # (the book's extent, 0.5 cm beyond the spine, 3 cm above the top for the fingers' width;
  # across the thickness the open fingers pass on both sides): when the sequence re-enters
  # Pre-Grasp with the hand above the book (the book slipped out of the lifted hand), the
  # hand first moves back past the spine, then down.  The reach from the ready posture and
  # the goal lie beyond the box's 3 cm influence, so they are the plain attractor's.
  # The hand turns at up to 1.5 rad/s, so that the turn takes about as long as the reach.
  # Turned at 3 rad/s, the wrist did the turn before the arm had moved, and J6 swung to within
  # 0.1 rad of its lower limit on the way. At 5 of the 16 upright poses of
  # benchmarks/bench_workspace.py the look-ahead saw J6 at its limit and inhibited Frontal
  # (2 of those books were not lifted). At 1.5 rad/s J6 keeps 0.09 rad or more there, and
  # all 16 are lifted by Frontal; at 2 of them (yaw +12 and +15 deg, y -0.45 and -0.50) the
  # look-ahead now sees J2 at its limit at 1.1 s, and the lift comes at 7.0 s, not 3.2 s.
  Pre-Grasp:
    parts:
    - name: position
      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: book::book}
      situation: {body: book::book, signal: position}
      task_gain: 40.0
      primitive: !LinearAttractorConfig
        goal: [-0.12, 0.0, 0.0]
        gain: 5.0
        max_speed: 0.7
        goal_range: 0.15
        avoid: {center: [0.0, 0.0, 0.0], half_extents: [0.09, 0.1, 0.15], influence: 0.03}
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: book::book,
         reference_rpy_deg: [90.0, -90.0, 90.0]}
      situation: {body: book::book, signal: up_axis}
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
  # Grasp: the grasp centre 2.5 cm behind the spine face (x = -0.085), the palm 3 cm before
  # it, same orientation.  goal_range 6 cm: the fingers close (Close waits for g < 0.65) once
  # the hand is within 3.9 cm of it.
  Grasp:
    parts:
    - name: position
      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: book::book}
      situation: {body: book::book, signal: position}
      task_gain: 40.0
      primitive: !LinearAttractorConfig
        goal: [-0.06, 0.0, 0.0]
        gain: 4.0
        max_speed: 0.25
        goal_range: 0.06
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: book::book,
         reference_rpy_deg: [90.0, -90.0, 90.0]}
      situation: {body: book::book, signal: up_axis}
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
  # the table frame: the arm must hold the hand's x and y against the fingers' squeeze once
  # Grasp, which held them relative to the book, is off), and the hand's orientation held as
  # it was then.  Its task gain is raised so that the hand's velocity lag under the book's
  # weight stays small.
  Lift:
    parts:
    - name: position
      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: table::table_top}
      situation: {body: book::book, signal: position}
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
         reference_rpy_deg: [90.0, -90.0, 90.0]}
      situation: {body: book::book, signal: up_axis}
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

  # ---------------------------------------------------------------- shared hand primitives
  # Fingers-Open: the pre-shape that passes both sides of the book: spread 0, F1 and F2 at
  # 0.6 rad, F3 straight (0), so that under Close's straight-line command in joint space F3
  # (1.44 rad to travel) and F1/F2 (0.84 rad) reach the book at about the same time.
  Fingers-Open:
    parts:
    - name: fingers
      coordinate: !JointPositions {}
      primitive: !FingersOpenConfig
        goal: [0.0, 0.6, 0.6, 0.0]
        gain: 6.0
        max_speed: 1.0
        goal_range: 0.85
  # Fingers-Close: towards 1.9 / 1.9 / 2.36 rad, beyond the ~1.44 rad contact on the 0.03 m
  # book, so the blocked fingers squeeze; F3's overshoot is twice F1's and F2's, so that its
  # torque balances theirs (the hand's torque grows with the commanded velocity when blocked).
  # At goal with 15 N of grasping force (sum of contact force magnitudes) on the book.  Its
  # prediction error also reads the load it holds (the fingers' upward force on the book, its
  # 5.9 N weight once lifted): a loss of 1 N or more makes p = 1.  A book that slips down
  # through the still-squeezing fingers sheds 2 N or more of it at once (it then hangs on
  # their kinetic friction, then stands on the table), while the lift's own accelerations
  # move the load by less than 0.3 N.
  Fingers-Close:
    parts:
    - name: fingers
      coordinate: !JointPositions {}
      task_gain: 40.0
      primitive: !FingersCloseConfig
        grasped_body: book::book
        goal: [0.0, 1.9, 1.9, 2.36]
        gain: 5.0
        max_speed: 6.0
        goal_range: 2.0
        grasp_force: 15.0
        position_weight: 0.5
        load_error_scale: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}

  # ---------------------------------------------------------------- Top (upright or flat)
  # From above the centre of the book's top, in its "across" heading frame (x across its
  # narrowest horizontal extent, y towards the arm's base, z up): the fingers close along x,
  # so they pinch an upright book's covers across its 3 cm thickness, near the top edge, and
  # take a flat book by the side faces across its 17 cm width.  The palm faces down, tilted
  # 45 deg away from the robot (reference rpy [180, 45, 90], z_H = (0, -0.71, -0.71)): the
  # wrist then sits 10 cm closer to the robot than above the grasp frame, which the arm needs
  # to reach over a book 0.8-0.9 m from its base.  Top-Pre-Grasp holds the hand 10 cm back
  # along the palm's axis from Top-Grasp, which puts the grasp frame 2.9 cm above the top;
  # the fingertips reach 5-7 cm beyond the grasp frame.  The fingers at 0.3 rad hold their
  # tips 13 cm either side of the hand axis, outside the book's width.
  Top-Pre-Grasp:
    parts:
    - name: position
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: across, origin: top,
         facing: arm::wam_base}
      situation: {body: book::book, signal: position}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.071, 0.081]
        gain: 4.0
        max_speed: 0.5
        goal_range: 0.04
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: across,
         facing: arm::wam_base, reference_rpy_deg: [180.0, 45.0, 90.0]}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 5.0
        max_speed: 2.0
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !ConstantResponsibility {value: 0.85}
    - name: fingers
      coordinate: !JointPositions {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  Top-Grasp:
    parts:
    - name: position
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: across, origin: top,
         facing: arm::wam_base}
      situation: {body: book::book, signal: position}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.0, 0.01]
        gain: 3.0
        max_speed: 0.2
        goal_range: 0.015
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: across,
         facing: arm::wam_base, reference_rpy_deg: [180.0, 45.0, 90.0]}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 3.0
        max_speed: 1.0
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !ConstantResponsibility {value: 0.85}
    - name: fingers
      coordinate: !JointPositions {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  # Top-Lift: 18 cm up from where the hand was, its orientation held (latched, as Lift).
  Top-Lift:
    parts:
    - name: position
      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: table::table_top}
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.0, 0.18]
        goal_reference: latched
        gain: 3.0
        max_speed: 0.08
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.08}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: table::table_top,
         reference_rpy_deg: [180.0, 45.0, 90.0]}
      task_gain: 600.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        goal_reference: latched
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}

  # ---------------------------------------------------------------- Slide-and-Grasp (flat)
  # Every approach and grasp primitive holds the same hand orientation in the book's heading
  # frame: palm down, F1/F2 on the book's -x side and F3 on its +x side, tilted 30 deg about
  # the heading x axis so that the palm faces slightly towards -y (reference rpy
  # [180, 30, 90]): the wrist then sits 9.5 cm closer to the robot than above the grasp frame,
  # which brings a book at the edge of the arm's reach within it.
  # Slide-Approach: the grasp frame 11.5 cm above the centre of the book's top, fingers
  # pre-shaped at 0.3 rad (tips 13 cm either side of the hand axis, outside the book's width).
  # The hand turns to its approach orientation at up to 3 rad/s, ahead of the 0.25 m/s of its
  # position: a hand that comes from beside the book (after the book fell over during another
  # skill) with its orientation still lagging can hold a finger at table height, which then
  # pushes the book along the table.
  Slide-Approach:
    parts:
    - name: position
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: heading, origin: top}
      situation: {body: book::book, signal: position}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.0, 0.115]
        gain: 3.0
        max_speed: 0.25
        goal_range: 0.03
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01,
           margin: 0.07}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: heading,
         reference_rpy_deg: [180.0, 30.0, 90.0]}
      situation: {body: book::book, signal: up_axis}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 6.0
        max_speed: 3.0
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.3
          steepness: -15.0
    - name: fingers
      coordinate: !JointPositions {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  # Slide-Grasp: the grasp frame 3.2 cm above the book's top, fingers still at 0.3 rad;
  # goal_range 1.5 cm: Fingers-Close starts within 1 cm, and its fingertips close on the side
  # faces 1-2 cm above the table.
  Slide-Grasp:
    parts:
    - name: position
      coordinate: !RelativePosition
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: heading, origin: top}
      situation: {body: book::book, signal: position}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.0, 0.032]
        gain: 3.0
        max_speed: 0.15
        goal_range: 0.015
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01,
           margin: 0.07}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: book::book, axes: heading,
         reference_rpy_deg: [180.0, 30.0, 90.0]}
      situation: {body: book::book, signal: up_axis}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 3.0
        max_speed: 1.0
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.3
          steepness: -15.0
    - name: fingers
      coordinate: !JointPositions {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  # Slide-Push: with Fingers-Close holding the book, the hand moves 8 cm towards the robot
  # (-x of the table) from where it was when the push came on (latched), its orientation
  # held; the book slides with it (book-table friction 0.62 x 5.9 N = 3.6 N), so that the
  # lift starts 7-8 cm closer to the arm's base.  goal_range 2 cm: the lift starts once the
  # hand is within 1.3 cm of the goal.
  Slide-Push:
    parts:
    - name: position
      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: table::table_top}
      situation: {body: book::book, signal: position}
      task_gain: 300.0
      primitive: !LinearAttractorConfig
        goal: [-0.08, 0.0, 0.0]
        goal_reference: latched
        gain: 3.0
        max_speed: 0.1
        goal_range: 0.02
        prediction: {time_constant: 0.05, error_scale: 0.1}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01,
           margin: 0.07}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: table::table_top,
         reference_rpy_deg: [180.0, 30.0, 90.0]}
      situation: {body: book::book, signal: up_axis}
      task_gain: 300.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        goal_reference: latched
        gain: 3.0
        max_speed: 1.0
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.3
          steepness: -15.0
  # Slide-Lift: 18 cm up from where the hand was after the push, orientation held (latched,
  # as Lift); Fingers-Close keeps squeezing.
  Slide-Lift:
    parts:
    - name: position
      coordinate: !RelativePosition {frame: hand::bh_grasp_frame, relative_to: table::table_top}
      situation: {body: book::book, signal: position}
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.0, 0.18]
        goal_reference: latched
        gain: 3.0
        max_speed: 0.12
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.08}
        responsibility: !ReachResponsibility
          {shoulder: arm::wam_link1, tool: hand::bh_grasp_frame, softness: 0.01,
           margin: 0.07}
    - name: orientation
      coordinate: !RelativeOrientation
        {frame: hand::bh_grasp_frame, relative_to: table::table_top,
         reference_rpy_deg: [180.0, 30.0, 90.0]}
      task_gain: 600.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        goal_reference: latched
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
