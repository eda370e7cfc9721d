# yaml-language-server: $schema=../docs/scenario.schema.json
# The paper's first experiment, live: the robot follows a person streamed by Xsens MVN (network streamer,
# UDP port 9763, pose messages) while she moves her arms, standing. Runs paced in real time until Ctrl-C
# or --duration. Dry run without the suit:
#   mcret stream scenarios/motions/hands_free.mvnx --to udp://127.0.0.1:9763 --loop &
#   mcret run scenarios/hands_free_live.yaml --duration 20
name: hands_free_live
robot: jvrc1
backend: {type: pybullet, physics_dt: 0.005, control: torque}  # one physics step per control period
dt: 0.005

environment:
  floor: {type: plane, height: 0.0, friction: 0.8, surface: ground}

links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {human: RightHand, human_offset: [0.0, -0.08, 0.0]}   # palm centre (the stream has no points)
  left_hand: {human: LeftHand, human_offset: [0.0, 0.08, 0.0]}

motion:
  type: stream
  url: udp://0.0.0.0:9763
  character: 0
  scale: auto
  silence: 0.2        # no data for 200 ms: the targets freeze, the robot holds
  resume: 0.5         # then it blends back to the live targets over 0.5 s

gains:
  init: {stiffness: 5, weight: 100}
  track: {stiffness: 40, weight: 1000}
  com: {stiffness: 10, weight: 10000}
  posture: {stiffness: 1, weight: 1}

init: {start: zero, lift: 0.05, tolerance: 0.01, timeout: 15.0, settle: 1.0}
self_collisions: robot
failure: {base_height_min: 0.5, tilt_max_deg: 30.0, unwanted_contact: true}
