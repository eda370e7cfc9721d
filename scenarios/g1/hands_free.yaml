# yaml-language-server: $schema=../../docs/scenario.schema.json
# ../hands_free.yaml on the Unitree G1 (robots/g1.yaml, pip install "mcret[g1]"): the same recording and the
# same gains; only the robot and what scales with its size change (scale: auto maps the person by the ratio of
# the pelvis heights, 0.757 m against JVRC-1's 0.8275 m; the fall threshold scales by the same ratio).
name: g1_hands_free
robot: g1
backend: {type: pybullet, physics_dt: 0.005, control: torque}  # one physics step per control period (PyBullet default: 240 Hz)
dt: 0.005

environment:
  floor: {type: plane, height: 0.0, friction: 0.8, surface: ground}

links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {human: RightHand, human_point: pRightHandPalm}
  left_hand: {human: LeftHand, human_point: pLeftHandPalm}

whole_body: true   # torso, head and arms follow the person's too (docs/whole_body.md)

motion:
  type: file
  file: ../motions/hands_free.mvnx
  scale: auto
  scaling: global  # the demo recording was planned in the robot's world with one global scale
  filter: {window: 0.25, order: 3}

gains:
  init: {stiffness: 5, weight: 100}
  track: {stiffness: 40, weight: 1000}
  com: {stiffness: 10, weight: 10000}
  posture: {stiffness: 1, weight: 1}

init: {start: zero, lift: 0.05, tolerance: 0.01, timeout: 15.0, settle: 1.0}
self_collisions: robot
failure: {base_height_min: 0.457, tilt_max_deg: 30.0, unwanted_contact: true}
