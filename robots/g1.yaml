# Unitree G1 robot module, 29 dof, rubber hands (data only, no code). The URDF and meshes come from the PyPI
# distribution example-robot-data (BSD-3-Clause), an optional extra: pip install "mcret[g1]".
# Geometry facts below were measured on the model of example-robot-data 6.0.0 (g1_29dof_rev_1_0.urdf):
# `mcret robot check g1` prints the figures derived from them (masses, standing CoM margin, surfaces).
name: g1
urdf: {distribution: example-robot-data, extra: g1,
       path: cmeel.prefix/share/example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf}
base_frame: pelvis
reference_joint_order: urdf

# Reference standing posture [rad]; every joint not listed is 0. The legs are Unitree's usual bent-knee stance
# (hip pitch -0.312, knee 0.669); the ankle pitch -0.357 makes hip + knee + ankle pitch 0, so the soles lie flat.
# The base height puts the sole surfaces (below) at z = 0: forward kinematics of this posture gives the sole
# centres 0.7567 m below the pelvis. Its CoM lies at x = 0.031 m, inside the soles (x in [-0.052, 0.118]).
# Arms: shoulders 0.2 rad forward and 0.2 rad out, elbows 0.6 rad (0 is a right angle on G1, positive extends):
# the hands hang in front of the thighs, 5 cm clear of them.
half_sitting:
  base: {xyz: [0.0, 0.0, 0.7567], rpy: [0.0, 0.0, 0.0]}
  joints:
    left_hip_pitch_joint: -0.312
    right_hip_pitch_joint: -0.312
    left_knee_joint: 0.669
    right_knee_joint: 0.669
    left_ankle_pitch_joint: -0.357
    right_ankle_pitch_joint: -0.357
    left_shoulder_pitch_joint: 0.2
    right_shoulder_pitch_joint: 0.2
    left_shoulder_roll_joint: 0.2
    right_shoulder_roll_joint: -0.2
    left_elbow_joint: 0.6
    right_elbow_joint: 0.6

# Contact surfaces: rectangles in a link frame (see jvrc1.yaml for the conventions).
surfaces:
  # The URDF's foot collision shapes are four spheres of radius 5 mm at z = -0.03 in the ankle-roll frame,
  # x = -0.05 and 0.12, y = +-0.025 (heel) and +-0.03 (toe): the sole plane is z = -0.035 and the rectangle is
  # the spheres' span, narrowed to the heel's +-0.025 so that every point of it is supported.
  RightSole: {frame: right_ankle_roll_link, center: [0.035, 0.0, -0.035], normal: [0, 0, -1], tangent: [1, 0, 0],
              size: [0.17, 0.05]}
  LeftSole: {frame: left_ankle_roll_link, center: [0.035, 0.0, -0.035], normal: [0, 0, -1], tangent: [1, 0, 0],
             size: [0.17, 0.05]}
  # The rubber hand is a rounded fist with no flat face. Its lowest side in the hand frame (z = -0.043, the
  # fist's underside with the forearm level) is the flattest: the mesh's vertices within 2 mm of that plane
  # span x in [0.094, 0.119] and y in [-0.043, -0.001] (left hand; mirrored on the right). The hand rests on that
  # patch; it is the hand contact surface.
  RightHand: {frame: right_rubber_hand, center: [0.1065, 0.022, -0.043], normal: [0, 0, -1], tangent: [1, 0, 0],
              size: [0.025, 0.04]}
  LeftHand: {frame: left_rubber_hand, center: [0.1065, -0.022, -0.043], normal: [0, 0, -1], tangent: [1, 0, 0],
             size: [0.025, 0.04]}

# The rubber hands have a visual mesh and no collision geometry in the URDF: without this, PyBullet would let
# them pass through a table, and the controller would have no hull to keep away from obstacles.
collision_from_visual: [left_rubber_hand, right_rubber_hand]

links_of_interest:
  right_foot: {frame: right_ankle_roll_link, surface: RightSole}
  left_foot: {frame: left_ankle_roll_link, surface: LeftSole}
  # The hand's own hull is the wrist-yaw link's (the rubber hand is fixed to it). The wrist links behind a
  # resting fist come within a few millimetres of its support, and the forearm (the elbow link, reaching 0.1 m
  # down the forearm) within about a centimetre of it.
  right_hand: {frame: right_rubber_hand, surface: RightHand,
               contact_links: [right_wrist_pitch_link, right_wrist_roll_link, right_elbow_link]}
  left_hand: {frame: left_rubber_hand, surface: LeftHand,
              contact_links: [left_wrist_pitch_link, left_wrist_roll_link, left_elbow_link]}

# The robot joints that play the human skeleton's roles (see jvrc1.yaml). G1 has no neck: its head is part of
# the torso link, so the skeleton names no head and whole-body tracking turns the torso only. The shoulder is
# the pitch joint, the first of the arm. Its origin lies 4 cm inwards of the roll joint, so at the zero posture
# the line from it to the elbow leans 15° inwards of the hanging upper arm: the upper-arm direction task carries
# that offset. (With the roll joint as the shoulder the offset is gone, but on table.yaml the right hand then
# stops 4 mm short of its placement, the arm's posture differing from the start; see docs/robots.md.)
skeleton:
  chest: torso_link
  right_shoulder: right_shoulder_pitch_joint
  right_elbow: right_elbow_joint
  right_wrist: right_wrist_yaw_joint
  left_shoulder: left_shoulder_pitch_joint
  left_elbow: left_elbow_joint
  left_wrist: left_wrist_yaw_joint
  right_hip: right_hip_pitch_joint
  right_knee: right_knee_joint
  right_ankle: right_ankle_pitch_joint
  left_hip: left_hip_pitch_joint
  left_knee: left_knee_joint
  left_ankle: left_ankle_pitch_joint

# Links whose collision shapes get a convex hull for distance queries (each merges every shape fixed to its
# joint: the torso's hull holds the head, the wrist-yaw hull the rubber hand, the pelvis hull its contour).
# Every link with a collision mesh in the URDF is one, the hip pitch and roll housings included (they stand
# out beside the pelvis at table height: without hulls the controller could not keep them off a table).
collision_bodies: [pelvis_contour_link, torso_link, right_shoulder_yaw_link, left_shoulder_yaw_link,
                   right_elbow_link, left_elbow_link, right_wrist_pitch_link, left_wrist_pitch_link,
                   right_wrist_yaw_link, left_wrist_yaw_link, right_hip_pitch_link, left_hip_pitch_link,
                   right_hip_roll_link, left_hip_roll_link, right_hip_yaw_link, left_hip_yaw_link,
                   right_knee_link, left_knee_link, right_ankle_roll_link, left_ankle_roll_link]

# Every collision body against every environment box: the defaults; the wrist links sit 5-10 mm above a
# resting fist's support and the forearms about 1 cm, so they get short distances.
environment_collisions:
  default: {d_i: 0.05, d_s: 0.01, xi: 0.3}
  bodies:
    right_wrist_pitch_link: {d_i: 0.03, d_s: 0.002, xi: 0.3}
    left_wrist_pitch_link: {d_i: 0.03, d_s: 0.002, xi: 0.3}
    right_elbow_link: {d_i: 0.04, d_s: 0.005, xi: 0.3}
    left_elbow_link: {d_i: 0.04, d_s: 0.005, xi: 0.3}

# Self-collision set: hands against the torso, pelvis, thighs and each other; elbows against the torso; knees.
self_collisions:
  - {body1: right_wrist_yaw_link, body2: torso_link, d_i: 0.05, d_s: 0.015, xi: 0.5}
  - {body1: left_wrist_yaw_link, body2: torso_link, d_i: 0.05, d_s: 0.015, xi: 0.5}
  - {body1: right_wrist_yaw_link, body2: pelvis_contour_link, d_i: 0.05, d_s: 0.015, xi: 0.5}
  - {body1: left_wrist_yaw_link, body2: pelvis_contour_link, d_i: 0.05, d_s: 0.015, xi: 0.5}
  - {body1: right_wrist_yaw_link, body2: left_wrist_yaw_link, d_i: 0.05, d_s: 0.015, xi: 0.5}
  - {body1: right_elbow_link, body2: torso_link, d_i: 0.04, d_s: 0.01, xi: 0.5}
  - {body1: left_elbow_link, body2: torso_link, d_i: 0.04, d_s: 0.01, xi: 0.5}
  - {body1: right_wrist_yaw_link, body2: right_hip_yaw_link, d_i: 0.04, d_s: 0.01, xi: 0.5}
  - {body1: left_wrist_yaw_link, body2: left_hip_yaw_link, d_i: 0.04, d_s: 0.01, xi: 0.5}
  - {body1: right_knee_link, body2: left_knee_link, d_i: 0.04, d_s: 0.01, xi: 0.5}

# Torque limits: the URDF's effort limits (no `torque_limits:` block): 139 N.m hip roll and knee, 88 N.m hip
# pitch/yaw and waist yaw, 35 N.m ankles and waist roll/pitch, 25 N.m shoulders, elbows and wrist roll, 5 N.m
# wrist pitch/yaw.

# PyBullet gives the four links without <inertial> (imu_in_torso, imu_in_pelvis, d435_link, mid360_link) 1 kg
# each (37.3 kg instead of 33.3 kg): they get this mass.
pybullet:
  missing_inertial_mass: 1.0e-6

# Braking reserve before a joint limit [rad/s²]: JVRC-1's value; the 5 N.m wrists (about 0.002 kg.m2 under
# them) and the 139 N.m knees (about 2 kg.m2) both give more than 20x that.
limit_deceleration: 20.0
