# yaml-language-server: $schema=../../docs/scenario.schema.json
# A real recording: CMU Graphics Lab motion-capture database, trial 79_09 (cgspeed BVH conversion, 31 joints,
# 120 Hz; the first 6 s, see ../motions/cmu/ATTRIBUTION.md). The person stands still (the root moves 2 cm),
# raises both hands in front to chest height within a second and holds them there. The robot stays on its feet:
# targets relative to the person's current pelvis, arms scaled per chain from the robot's shoulders. Nothing
# here was tuned for this clip: default gains, default collision handling.
name: cmu_79_09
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
  file: ../motions/cmu/79_09.bvh
  units: 0.056444        # the cgspeed conversion's length unit [m]
  up: y
  relative_to: pelvis    # the person steps; the robot follows their arms relative to their body
