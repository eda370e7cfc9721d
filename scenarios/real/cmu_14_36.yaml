# yaml-language-server: $schema=../../docs/scenario.schema.json
# A real recording: CMU Graphics Lab motion-capture database, trial 14_36 (cgspeed BVH conversion, 31 joints,
# 120 Hz; the first 9 s, see ../motions/cmu/ATTRIBUTION.md). The person starts with the arms hanging, swings
# both hands back, brings them forward to chest height, holds them there for about 3 s and lowers them, while
# walking (the root moves 0.83 m). The robot stays on its feet:
# targets relative to the person's current pelvis, arms scaled per chain from the robot's shoulders. Nothing
# here was tuned for this clip: default gains, default collision handling.
name: cmu_14_36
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
  file: ../motions/cmu/14_36.bvh
  units: 0.056444        # the cgspeed conversion's length unit [m]
  up: y
  relative_to: pelvis    # the person steps; the robot follows their arms relative to their body
