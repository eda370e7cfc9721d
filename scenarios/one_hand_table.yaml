# yaml-language-server: $schema=../docs/scenario.schema.json
# A one-hand table scenario written the way docs/scenarios.md describes it, with no `collisions:` block:
# every robot collision body is kept from the table (collisions: auto). The right hand reaches over the
# table, is put on it at t = 2.5 s, leans on it for 2.5 s and comes back; the left hand stays at its
# half-sitting position. Hand keyframes are in the robot's world (the hand surface centre, metres).
name: one_hand_table
robot: jvrc1
backend: {type: pybullet, physics_dt: 0.005}
dt: 0.005

environment:
  floor: {type: plane, surface: ground}
  table:
    type: box
    size: [0.4, 1.0, 0.04]
    pose: {xyz: [0.50, 0.0, 0.70]}     # near edge 0.30 m in front of the pelvis, top at 0.72 m
    surfaces: [{name: table_top, face: +z}]

links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {}
  left_hand: {}

motion:
  type: keyframes
  links:
    right_hand:
      - {t: 0.0, xyz: [0.132, -0.344, 0.731]}   # half-sitting
      - {t: 1.8, xyz: [0.40, -0.22, 0.80]}      # above the table
      - {t: 2.5, xyz: [0.40, -0.22, 0.72]}      # on it
      - {t: 5.0, xyz: [0.40, -0.22, 0.72]}
      - {t: 6.0, xyz: [0.40, -0.22, 0.85]}      # lifted
      - {t: 7.0, xyz: [0.132, -0.344, 0.731]}   # back
    left_hand:
      - {t: 0.0, xyz: [0.132, 0.344, 0.731]}

events:
  - {link: right_hand, surface: table_top, t: 2.5, type: enter}
  - {link: right_hand, surface: table_top, t: 5.0, type: leave}

stabilize: {t_epsilon: 1.0, handoff: 0.1}
