# yaml-language-server: $schema=../../docs/scenario.schema.json
# ../table.yaml on the Unitree G1 (robots/g1.yaml, pip install "mcret[g1]"): the same recording, the same six
# events extracted from it and the same gains; the table is scaled for the robot's size. scale: auto maps the
# person by the ratio of the pelvis heights, 0.757 m against JVRC-1's 0.8275 m (0.9148), so the table's pose and
# size scale by that ratio too: its top is 0.6587 m high (0.72 m on JVRC-1), the same fraction of the pelvis
# height, and its front edge 0.256 m ahead (0.28 m). The fall threshold scales by the same ratio. No
# `collisions:` block: every robot body is kept from the table by the module's defaults.
name: g1_table
robot: g1
backend: {type: pybullet, physics_dt: 0.005, control: torque}  # one physics step per control period (PyBullet default: 240 Hz)
dt: 0.005

environment:
  floor: {type: plane, height: 0.0, friction: 0.8, surface: ground}
  table:
    type: box
    size: [0.4574, 0.9148, 0.04]    # top at z = 0.6587 m, front edge at x = 0.2562 m
    pose: {xyz: [0.4849, 0.0, 0.6387]}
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
  file: ../motions/table.mvnx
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

self_collisions: robot

failure: {base_height_min: 0.457, tilt_max_deg: 30.0, unwanted_contact: true}
output: {dir: runs}
