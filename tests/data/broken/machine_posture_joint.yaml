# expect: 26:34 states.Bow.posture.WAIST_PP: Posture: the robot has no joint 'WAIST_PP'
robot: jvrc1
backend: {type: kinematic}
dt: 0.005
environment:
  floor: {type: plane, surface: ground}
  table:
    type: box
    size: [0.5, 1.0, 0.04]
    pose: {xyz: [0.53, 0.0, 0.70]}
    surfaces: [{name: table_top, face: +z}]
links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {human: rh}
motion:
  type: keyframes
  links:
    rh:
      - {t: 0.0, xyz: [0.08, -0.35, 0.71]}
      - {t: 4.0, xyz: [0.38, -0.22, 0.72]}
events:
  - {link: right_hand, surface: table_top, t: 2.0, type: enter}
  - {link: right_hand, surface: table_top, t: 3.0, type: leave}
states:
  Bow: {base: Posture, posture: {WAIST_PP: 0.3}}
transitions:
  - [Init, initialized, Bow]
  - [Bow, reached, Track, start_clock]
