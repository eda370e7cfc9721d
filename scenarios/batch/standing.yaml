# yaml-language-server: $schema=../../docs/scenario.schema.json
# Batch template (mcret batch): the robot stands on both feet and follows the person's arms, torso and head,
# relative to the person's current pelvis. `mcret batch` sets motion.file for each item; a manifest can
# override any field per motion (scenarios/batch/recordings.yaml). Default gains, default collision handling.
name: standing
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

whole_body: true

motion:
  type: file
  file: ../motions/cmu/14_10.bvh   # replaced by each item
  units: 0.056444                  # CMU's cgspeed BVH conversion; Xsens files override it (recordings.yaml)
  up: y
  relative_to: pelvis
