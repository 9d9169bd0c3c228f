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
# (its workspace mixture saturates at 1, Top's peaks at 0.8): a flat 3 cm book is wider than the
# BarrettHand's finger span can enclose from above, so Top is the fallback of the hierarchy, not
# its first choice.
#
# Shared primitives: Fingers-Open and Fingers-Close are children of all three sequence skills;
# each receives the probabilistic OR of its parents' activations, a = 1 - prod_k (1 - a_k).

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

  # Top grasp of the flat book, in the spirit of Table I (same order and weights): the hand
  # comes from above, palm down, fingers closing across the book's 0.17 m width.
  # Order: Top-Pre-Grasp, Top-Grasp, Fingers-Open, Fingers-Close, Top-Lift.
  Top:
    children: [Top-Pre-Grasp, Top-Grasp, Fingers-Open, Fingers-Close, Top-Lift]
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

  # Slide-and-Grasp of the flat book: push it with the palm towards the table's -y edge until
  # it overhangs, then grasp the overhang (F3 below, F1/F2 above) and lift.
  # Order: Slide-Approach, Slide-Push, Slide-Pre-Grasp, Fingers-Open, Slide-Grasp,
  #        Fingers-Close, Slide-Lift.
  # A chain in the pattern of Table I: each primitive waits for its predecessor's goal
  # (W_g = -1.5) and switches it off (W_i = -4); the approach and the push are held off while
  # the fingers close (-4 from Fingers-Close); Fingers-Open waits for the push (-1.5) and is
  # switched off by Fingers-Close; Fingers-Close waits for Slide-Grasp, and Slide-Lift for
  # Fingers-Close.
  Slide-and-Grasp:
    children: [Slide-Approach, Slide-Push, Slide-Pre-Grasp, Fingers-Open, Slide-Grasp,
               Fingers-Close, Slide-Lift]
    W_i: [[3.6, -4.0, 0.0, 0.0, 0.0, -4.0, 0.0],
          [0.0, 3.6, -4.0, 0.0, 0.0, -4.0, 0.0],
          [0.0, 0.0, 3.6, 0.0, -4.0, 0.0, 0.0],
          [0.0, 0.0, 0.0, 3.6, 0.0, -4.0, 0.0],
          [0.0, 0.0, 0.0, 0.0, 3.6, 0.0, -4.0],
          [-4.0, -4.0, 0.0, 0.0, 0.0, 3.6, 0.0],
          [-4.0, -4.0, 0.0, 0.0, 0.0, 0.0, 3.6]]
    W_g: [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
          [-1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
          [0.0, -1.5, 0.0, 0.0, 0.0, 0.0, 0.0],
          [0.0, -1.5, 0.0, 0.0, 0.0, 0.0, 0.0],
          [0.0, 0.0, -0.8, -0.8, 0.0, 0.0, 0.0],
          [0.0, 0.0, 0.0, 0.0, -1.5, 0.0, 0.0],
          [0.0, 0.0, 0.0, 0.0, 0.0, -1.5, 0.0]]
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
  # closing along the book's width x: R_BH = [-z_B, x_B, -y_B] (reference rpy [-90, 0, -90]).
  Top-Pre-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInBook {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.18, 0.0]
        gain: 2.0
        max_speed: 0.15
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35]]
          weights: [0.8]
    - name: orientation
      coordinate: !HandOrientationInBook {reference_rpy_deg: [-90.0, 0.0, -90.0]}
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
  Top-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInBook {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.08, 0.0]
        gain: 2.0
        max_speed: 0.1
        goal_range: 0.06
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35]]
          weights: [0.8]
    - name: orientation
      coordinate: !HandOrientationInBook {reference_rpy_deg: [-90.0, 0.0, -90.0]}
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
  Top-Lift:
    parts:
    - name: height
      coordinate: !HandHeightAboveTable {}
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.25]
        gain: 2.0
        max_speed: 0.12
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.05}
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 0.0, -90.0]}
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
  # Table frame T: origin on the top surface at world (0.45, 0, 0.75); the table's -y edge is
  # at T y = -0.6.  The flat book of book_flat lies at T (0.35, -0.4, 0.015).
  # Slide-Approach: the palm 6 cm above the book's +y half, palm down (reference: hand z down,
  # x along world x).
  Slide-Approach:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.35, -0.35, 0.12]
        gain: 2.0
        max_speed: 0.15
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.05}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8], [0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 0.0, 0.0]}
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
  # Slide-Push: the palm pressed onto the book (goal 1 cm into its top) and moved 15 cm
  # towards the -y edge, so that the book overhangs it by about 7 cm.  Palm down with the
  # fingers at flexion 0, the hand's lowest collision point is 0.9 cm above the grasp frame
  # (not the 5.5 cm of the bare palm), so the grasp frame goes to 1.2 cm above the table.
  Slide-Push:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      situation: book_position
      primitive: !LinearAttractorConfig
        goal: [0.35, -0.50, 0.012]
        gain: 2.0
        max_speed: 0.1
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.1}
        responsibility: !GaussianMixtureResponsibility
          centers: [[0.7, -0.3, 0.8], [0.7, -0.3, 0.8]]
          widths: [[0.35, 0.35, 0.35], [0.35, 0.35, 0.35]]
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [180.0, 0.0, 0.0]}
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
  # Slide-Pre-Grasp: beside the overhang, palm facing +y (towards the book's edge), F3 below
  # the table level (hand +y down), 8 cm from the edge of the overhang.
  Slide-Pre-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInTable {}
      primitive: !LinearAttractorConfig
        goal: [0.35, -0.76, 0.015]
        gain: 2.0
        max_speed: 0.15
        goal_range: 0.15
        prediction: {time_constant: 0.05, error_scale: 0.05}
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [-90.0, 0.0, 0.0]}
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
  # Slide-Grasp: the grasp centre onto the overhang, relative to the (moved) book.
  Slide-Grasp:
    parts:
    - name: position
      coordinate: !HandPositionInBook {}
      primitive: !LinearAttractorConfig
        goal: [0.0, 0.0, 0.16]
        gain: 2.0
        max_speed: 0.1
        goal_range: 0.06
        prediction: {time_constant: 0.05, error_scale: 0.05}
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [-90.0, 0.0, 0.0]}
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
  Slide-Lift:
    parts:
    - name: height
      coordinate: !HandHeightAboveTable {}
      task_gain: 600.0
      primitive: !LinearAttractorConfig
        goal: [0.20]
        gain: 2.0
        max_speed: 0.12
        goal_range: 0.18
        prediction: {time_constant: 0.05, error_scale: 0.05}
    - name: orientation
      coordinate: !HandOrientationInTable {reference_rpy_deg: [-90.0, 0.0, 0.0]}
      task_gain: 600.0
      primitive: !OrientationAttractorConfig
        goal: [1.0, 0.0, 0.0, 0.0]
        gain: 2.0
        max_speed: 0.5
        goal_range: 0.5
        prediction: {time_constant: 0.05, error_scale: 0.3}
