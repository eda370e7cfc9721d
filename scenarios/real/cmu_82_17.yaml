# yaml-language-server: $schema=../../docs/scenario.schema.json
# A real recording: CMU Graphics Lab motion-capture database, trial 82_17 (cgspeed BVH conversion, 31 joints,
# 120 Hz; the first 6 s, see ../motions/cmu/ATTRIBUTION.md). The person stands with the arms hanging, then
# reaches up with the hands and shifts their weight (the root moves up to 0.41 m). The robot stays on its feet:
# targets relative to the person's current pelvis, arms scaled per chain from the robot's shoulders. Nothing
# here was tuned for this clip: default gains, default collision handling.
name: cmu_82_17
robot: jvrc1
backend: {type: pybullet, physics_dt: 0.005}
dt: 0.005

environment:
  floor: {type: plane, surface: ground}

links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {human: RightHand}
  left_hand: {human: LeftHand}

whole_body: true   # torso, head and arms follow the person's too (docs/whole_body.md)

motion:
  type: file
  file: ../motions/cmu/82_17.bvh
  units: 0.056444        # the cgspeed conversion's length unit [m]
  up: y
  relative_to: pelvis    # the person steps; the robot follows their arms relative to their body
