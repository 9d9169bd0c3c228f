# The Grasp Box hierarchy of the paper's Fig. 3: a competitive skill over three sequence skills
# (Frontal, Top, Slide-and-Grasp), each an activation dynamics over its movement primitives.
#
# Load with drake_hds.skills.load_skill_spec; build with drake_hds.skills.add_skill_hierarchy.
# Rows and columns of W_i and W_g follow `children`; row i is the neuron that receives.
# The diagonal of W_i is the self-excitation w0 = 3.6 (Section IV); negative entries inhibit.
#
# Coordinates.  The book frame B is at the book's centre: x along its 0.17 m width (the spine on
# the -x side, facing the robot when upright), y along its 0.03 m thickness, z along its 0.24 m
# height.  The hand frame H is the palm's grasp centre: +z out of the palm, F3 on its +y side.
# Orientations are measured in a reference frame R fixed to the book (or table) at the grasp
# orientation, so that every orientation goal is the identity quaternion.
#
# Responsibility (the situation input is the book's up axis, its z axis in the world, and the
# book's position): Frontal's position primitives are responsible when the book stands upright
# (up-axis z component above 0.7); Top's and Slide-and-Grasp's when it lies flat (below 0.3);
# every hand-position primitive also needs the book within the arm's workspace (a two-component
# Gaussian mixture on the book position whose sum saturates at r = 1 inside ~0.3 m of the
# table region in front of the robot).  Among the flat-book skills Slide-and-Grasp is preferred
# (its workspace mixture saturates at 1, Top's peaks at 0.8): the flat book of book_flat lies at
# the edge of the arm's reach (its centre 0.89 m from the base axis; a palm-down hand at its
# centre, 6 cm above the table, is 3.7 cm out of reach), so the preferred skill grasps it with a
# tilted hand and slides it towards the robot before lifting; Top is the fallback.
#
# Shared primitives: Fingers-Close is a child of all three sequence skills, Fingers-Open of
# Frontal (the flat-book skills pre-shape the fingers in their own primitives); a shared
# primitive receives the probabilistic OR of its parents' activations, a = 1 - prod_k (1 - a_k).

root: Grasp-Box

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
    w_r: 1.5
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

  # Top grasp of the flat book, in the spirit of Table I: the hand comes from above, palm
  # down, the fingertips closing on the side faces of the book's 0.17 m width.  The fingers'
  # pre-shape is a part of Top-Pre-Grasp and Top-Grasp, so Fingers-Open is not a child.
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
  # facing the spine, fingers on both sides of the book's thickness.
  Pre-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInBook {}
      situation: book_position
      task_gain: 40.0
      primitive: !LinearAttractorConfig
        goal: [-0.12, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.15
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.85], [0.7, -0.3, 0.85]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInBook {reference_rpy_deg: [90.0, -90.0, 90.0]}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.5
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
      coordinate: !HandPositionInBook {}
      situation: book_position
      task_gain: 40.0
      primitive: !LinearAttractorConfig
        goal: [-0.06, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.1
        goal_range: 0.06
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.85], [0.7, -0.3, 0.85]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInBook {reference_rpy_deg: [90.0, -90.0, 90.0]}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.7
          steepness: 15.0
  # Lift: the grasp centre 18 cm straight up, to a point of the table frame above the book's
  # place in the book_upright scene (grasp centre at T (0.29, -0.4, 0.12)); a position in the
  # table frame, since the arm must hold the hand's x and y against the fingers' squeeze once
  # Grasp (which held them relative to the book) is switched off.  Its task gain is raised so
  # that the hand's velocity lag under the book's weight stays small.  The hand's orientation
  # is held in the table frame.
  Lift:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      situation: book_position
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.29, -0.4, 0.30]
        gain: 4.0
        max_speed: 0.12
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.08}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.85], [0.7, -0.3, 0.85]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [90.0, -90.0, 90.0]}
      task_gain: 600.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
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
      coordinate: !FingerJoints {}
      primitive: !FingersOpenConfig
        goal: [0.0, 0.6, 0.6, 0.0]
        gain: 4.0
        max_speed: 0.5
        goal_range: 0.85
  # Fingers-Close: towards 1.9 / 1.9 / 2.36 rad, beyond the ~1.44 rad contact on the 0.03 m
  # book, so the blocked fingers squeeze; F3's overshoot is twice F1's and F2's, so that its
  # torque balances theirs (the hand's torque grows with the commanded velocity when blocked).
  # At goal with 15 N of grasping force (sum of contact force magnitudes).
  Fingers-Close:
    parts:
    - name: fingers
      coordinate: !FingerJoints {}
      task_gain: 40.0
      primitive: !FingersCloseConfig
        goal: [0.0, 1.9, 1.9, 2.36]
        gain: 5.0
        max_speed: 6.0
        goal_range: 2.0
        grasp_force: 15.0
        position_weight: 0.5
        prediction: {time_constant: 0.05, error_scale: 1.0}

  # ---------------------------------------------------------------- Top (flat book)
  # Hand above the book's centre (book y is up when it lies flat), palm down, F1/F2 and F3
  # closing along the book's width x: R_BH = [-z_B, x_B, -y_B], reference rpy [45, 90, -45]
  # (the pitch of 90 deg is forced: R_BH's bottom-left entry is -1).  The fingers at 0.3 rad
  # hold their tips 13 cm either side of the hand axis, outside the book's width; Top-Grasp
  # puts the grasp frame 4.4 cm above the book's centre (5.9 cm above the table), where the
  # closing fingertips meet the book's side faces at about 0.8 rad, 1-2 cm above the table.
  Top-Pre-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInBook {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.15, 0.0]
        gain: 3.0
        max_speed: 0.2
        goal_range: 0.04
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35]]
          weights: [0.8]
    - name: orientation
      coordinate: !HandOrientationInBook {reference_rpy_deg: [45.0, 90.0, -45.0]}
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
      coordinate: !FingerJoints {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  Top-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInBook {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.044, 0.0]
        gain: 3.0
        max_speed: 0.2
        goal_range: 0.015
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35]]
          weights: [0.8]
    - name: orientation
      coordinate: !HandOrientationInBook {reference_rpy_deg: [45.0, 90.0, -45.0]}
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
      coordinate: !FingerJoints {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  # Top-Lift: the grasp centre 25 cm above the table, at the book's place in book_flat, held in
  # the table frame with raised task gains (as Lift).
  Top-Lift:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.35, -0.40, 0.25]
        gain: 3.0
        max_speed: 0.12
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.08}
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 0.0, 90.0]}
      task_gain: 600.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.3
          steepness: -15.0

  # ---------------------------------------------------------------- Slide-and-Grasp (flat)
  # Table frame T: origin on the top surface at world (0.45, 0, 0.75).  The flat book of
  # book_flat lies at T (0.35, -0.4, 0.015), its centre 0.89 m from the arm's base axis.
  # Every Slide primitive holds the same hand orientation: palm down, F1/F2 on the -x side and
  # F3 on the +x side (hand y along world x), tilted 30 deg about x so that the palm faces
  # slightly towards -y (reference rpy [180, 30, 90]): the wrist then sits 9.5 cm closer to the
  # robot than above the grasp frame, which brings the book's centre within reach (untilted,
  # the arm misses it by 3.7 cm).
  # Slide-Approach: the grasp frame 13 cm above the book's centre, fingers pre-shaped at 0.3 rad
  # (tips 13 cm either side of the hand axis, outside the book's width).
  Slide-Approach:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.35, -0.40, 0.13]
        gain: 3.0
        max_speed: 0.25
        goal_range: 0.03
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8], [0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 30.0, 90.0]}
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
      coordinate: !FingerJoints {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  # Slide-Push: with Fingers-Close holding the book, the hand moves 8 cm towards -x at the
  # grasp height; the book slides with it (book-table friction 0.62 x 5.9 N = 3.6 N), about 8 cm
  # in the diagnostic runs, so that the lift starts 0.82 m instead of 0.89 m from the base axis.
  # goal_range 2 cm: the lift starts once the hand is within 1.3 cm of the goal.
  Slide-Push:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      situation: book_position
      task_gain: 300.0
      primitive: !LinearAttractorConfig
        goal: [0.27, -0.40, 0.062]
        gain: 3.0
        max_speed: 0.1
        goal_range: 0.02
        prediction: {time_constant: 0.05, error_scale: 0.1}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8], [0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 30.0, 90.0]}
      task_gain: 300.0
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
  # Slide-Grasp: the grasp frame 4.7 cm above the book's centre (6.2 cm above the table,
  # relative to the book), fingers still at 0.3 rad; goal_range 1.5 cm: Fingers-Close starts
  # within 1 cm, and its fingertips close on the side faces 1-2 cm above the table.
  Slide-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInBook {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.047, 0.0]
        gain: 3.0
        max_speed: 0.15
        goal_range: 0.015
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8], [0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 30.0, 90.0]}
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
      coordinate: !FingerJoints {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.3, 0.3, 0.3]
        gain: 4.0
        max_speed: 1.5
        goal_range: 1.0
        prediction: {time_constant: 0.05, error_scale: 1.0}
  # Slide-Lift: the grasp centre 25 cm above the table, above the book's place after the push,
  # in the table frame with raised task gains (as Lift); Fingers-Close keeps squeezing.
  Slide-Lift:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      situation: book_position
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.27, -0.40, 0.25]
        gain: 3.0
        max_speed: 0.12
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.08}
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 30.0, 90.0]}
      task_gain: 600.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
        responsibility: !SigmoidResponsibility
          direction: [0.0, 0.0, 1.0]
          threshold: 0.3
          steepness: -15.0
