# yaml-language-server: $schema=../docs/scenario.schema.json
# The paper's second experiment (Di Fava et al. 2016, section IV): standing on both feet, six contact
# changes of the hands with a table: right hand on, off, on again; left hand on, off; right hand off.
# The motion is a recording (Xsens MVNX, written by `mcret demo-motions`): the person stands at a table and
# puts her hands on it and takes them off; the six contact events are extracted from the recording
# (events: auto) against where the table stood in the recording room (motion.recording).
name: table
robot: jvrc1
backend: {type: pybullet, physics_dt: 0.005, control: torque}  # one physics step per control period (PyBullet default: 240 Hz)
dt: 0.005

environment:
  floor: {type: plane, height: 0.0, friction: 0.8, surface: ground}
  table:
    type: box
    size: [0.5, 1.0, 0.04]          # top at z = 0.72 m, front edge at x = 0.28 m
    pose: {xyz: [0.53, 0.0, 0.70]}
    friction: 0.7
    surfaces: [{name: table_top, face: +z}]

links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {human: RightHand, human_point: pRightHandPalm}
  left_hand: {human: LeftHand, human_point: pLeftHandPalm}

whole_body: true   # torso, head and arms follow the person's too (docs/whole_body.md)

motion:
  type: file
  file: motions/table.mvnx
  scale: auto                       # robot/human pelvis height (leg length) ratio, for everything:
  scaling: global                   # the demo recording was planned in the robot's world with this mapping
  filter: {window: 0.25, order: 3}  # Savitzky–Golay: smoothing and reference velocity/acceleration
  detection: {enter_distance: 0.02, leave_distance: 0.03, max_speed: 0.3, min_dwell: 0.2}
  recording:                        # the real table, in the recording frame (metres, Z up)
    table:
      type: box
      size: [0.5734, 1.1468, 0.0459]
      pose: {xyz: [0.6078, 0.0, 0.8038]}
      surfaces: [{name: table_top, face: +z}]

events: auto

gains:
  init: {stiffness: 5, weight: 100}
  track: {stiffness: 40, weight: 1000}
  stabilize: {stiffness: 20, weight: 1000, normal_weight: 5000}
  com: {stiffness: 10, weight: 10000}
  posture: {stiffness: 1, weight: 1}

stabilize: {t_epsilon: 1.0, completion: {distance: 0.005, angle_deg: 3.0, timeout: 3.0}, handoff: 0.1}
init: {start: zero, lift: 0.05, tolerance: 0.01, timeout: 15.0, settle: 1.0}

collisions:
  - {body1: R_WRIST_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}   # off while the hand is placed / on it
  - {body1: L_WRIST_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}
  - {body1: R_ELBOW_Y_S, body2: table, d_i: 0.03, d_s: 0.002, xi: 0.3}  # wrist drum, just above the hand edge
  - {body1: L_ELBOW_Y_S, body2: table, d_i: 0.03, d_s: 0.002, xi: 0.3}
  - {body1: R_ELBOW_P_S, body2: table, d_i: 0.04, d_s: 0.005, xi: 0.3}  # forearms
  - {body1: L_ELBOW_P_S, body2: table, d_i: 0.04, d_s: 0.005, xi: 0.3}
  - {body1: R_HIP_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}
  - {body1: L_HIP_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}
self_collisions: robot

failure: {base_height_min: 0.5, tilt_max_deg: 30.0, unwanted_contact: true}
output: {dir: runs}
