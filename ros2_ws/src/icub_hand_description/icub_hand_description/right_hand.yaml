# The right iCub hand: the one description used by the planner, the simulator,
# the contact evaluator and the controller. Units: m, rad, s, N.
#
# Frame `palm` = iKin's hand end-effector ("dh") frame: x along the extended
# fingers, z out of the palm on its inner side (fingers flex toward +z),
# y = z x x. Each flexion joint rotates its link about the finger's flexion axis
# a, so that a link along u moves toward n = a x u as it flexes.
#
# Sources (see README.md): [M] icub-models URDF iCubGazeboV2_5_visuomanip
# (positions computed in the dh frame); [K] iKin iCubFinger DH tables;
# [C] CouplingICubHandMk2; [G] gazebo hand configuration; [S] Schmitz et al.
# 2010 fingertip sensor; est. = our estimate where no source gives a number.
# The chains are planar per finger: the URDF's sub-millimetre splay of the
# flexion axes is dropped (est.), so that the paper's planar template applies.

palm:
  # Collision box, full extents. est.: MCP row about 50 mm wide, wrist to MCP
  # about 76 mm; its inner face lies at z = -2 mm, just under the thumb base.
  center: [-0.030, -0.005, -0.012]
  size: [0.080, 0.060, 0.020]

motors:
  # Motor space, in the order of every Float64MultiArray command. range in rad
  # ([G] 0-60, 0-90, 0-180 deg); max_velocity 100 deg/s, the fastest close_hand
  # velocity of actionsRenderingEngine.
  - {name: r_hand_finger, range: [0.0, 1.0471976], max_velocity: 1.7453293}
  - {name: r_thumb_oppose, range: [0.0, 1.5707963], max_velocity: 1.7453293}
  - {name: r_thumb_proximal, range: [0.0, 1.5707963], max_velocity: 1.7453293}
  - {name: r_thumb_distal, range: [0.0, 3.1415927], max_velocity: 1.7453293}
  - {name: r_index_proximal, range: [0.0, 1.5707963], max_velocity: 1.7453293}
  - {name: r_index_distal, range: [0.0, 3.1415927], max_velocity: 1.7453293}
  - {name: r_middle_proximal, range: [0.0, 1.5707963], max_velocity: 1.7453293}
  - {name: r_middle_distal, range: [0.0, 3.1415927], max_velocity: 1.7453293}

distal_coupling:
  # Paper eqs. (5), (9), (11): one tendon, pulled by the distal motor, wraps
  # joints 2 and 3; a return spring on each joint shares the motion. Radii and
  # stiffnesses are not published (est.): equal radii and equal springs give
  # iCub's free-motion coupling q2 = q3 = motor / 2 [C]; the motor pulley
  # radius equals the joint radii so that the tendon length is r (q2 + q3).
  pulley_radii: [0.0050, 0.0050]        # r_2, r_3
  motor_pulley_radius: 0.0050           # r_m
  spring_stiffness: [0.020, 0.020]      # k_2, k_3, N m / rad

phalanx_radius: 0.0065                  # capsule radius of every link; [S] fingertip 13 mm wide

fingertip:
  # The pad is the last 14.5 mm of the fingertip [S], on its flexion side, round
  # end included. 12 taxels [S]: 4 rows x 3 columns at -40, 0, +40 deg from the
  # pad normal; rows at arc lengths from the fingertip's end pole along the pad's
  # midline, three on the rounded end, the third at its rim (est.: the official
  # taxel positions are not found).
  pad_length: 0.0145
  taxel_rows_from_tip: [0.0030, 0.0065, 0.0100, 0.0135]
  taxel_column_angles: [-0.6981317, 0.0, 0.6981317]
  taxel_radius: 0.0022

fingers:
  thumb:
    theta0:
      # Opposition: rotates the thumb from lying along -y in the palm plane
      # (0) to pointing along +z, opposing the fingers (pi/2). [M] thumb_0.
      joint: r_hand_thumb_0_joint
      motor: r_thumb_oppose
      motor_offset: 0.0                 # theta0 = offset + gain * motor
      motor_gain: 1.0
      origin: [-0.0235, -0.0120, -0.0015]
      axis: [-1.0, 0.0, 0.0]
      range: [0.0, 1.5707963]
    # At theta0 = 0; 21.0 mm from the opposition axis [K] (its 5.6 mm offset dropped).
    flexion_origin: [-0.0235, -0.0330, -0.0015]
    extension_direction: [0.0, -1.0, 0.0]
    flexion_axis: [0.0, 0.0, 1.0]
    link_lengths: [0.0260, 0.0220, 0.0168]           # [M], [K]
    joints: [r_hand_thumb_1_joint, r_hand_thumb_2_joint, r_hand_thumb_3_joint]
    joint_ranges: [[0.0, 1.5707963], [0.0, 1.5707963], [0.0, 1.5707963]]
    proximal_motor: r_thumb_proximal
    distal_motor: r_thumb_distal
  index:
    theta0:
      # Abduction, positive away from the middle finger. iCub couples it to
      # r_hand_finger: index_0 = -(20 deg - motor / 3) [K]; our sign is flipped.
      joint: r_hand_index_0_joint
      motor: r_hand_finger
      motor_offset: 0.3490659
      motor_gain: -0.3333333
      origin: [0.00246, -0.02532, -0.01097]          # [K] H0
      axis: [0.0, 0.0, -1.0]
      range: [0.0, 0.3490659]
    flexion_origin: [0.0166, -0.0255, -0.0108]       # [M] index_1
    extension_direction: [1.0, 0.0, 0.0]
    flexion_axis: [0.0, -1.0, 0.0]
    link_lengths: [0.0259, 0.0220, 0.0168]           # [M], [K]
    joints: [r_hand_index_1_joint, r_hand_index_2_joint, r_hand_index_3_joint]
    joint_ranges: [[0.0, 1.5707963], [0.0, 1.5707963], [0.0, 1.5707963]]
    proximal_motor: r_index_proximal
    distal_motor: r_index_distal
  middle:
    # No abduction: middle_0 is fixed on the iCub.
    flexion_origin: [0.0178, -0.0076, -0.0116]       # [M] middle_1
    extension_direction: [1.0, 0.0, 0.0]
    flexion_axis: [0.0, -1.0, 0.0]
    # [M] 25.8 mm; iKin says 28.5 mm: the URDF is taken, since the meshes match it.
    link_lengths: [0.0258, 0.0240, 0.0168]
    joints: [r_hand_middle_1_joint, r_hand_middle_2_joint, r_hand_middle_3_joint]
    joint_ranges: [[0.0, 1.5707963], [0.0, 1.5707963], [0.0, 1.5707963]]
    proximal_motor: r_middle_proximal
    distal_motor: r_middle_distal
