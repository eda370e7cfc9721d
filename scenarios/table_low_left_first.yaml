# yaml-language-server: $schema=../docs/scenario.schema.json
# Written from docs/scenarios.md alone: a lower, wider table further to the left, the left hand first,
# both hands on the table together, and a named gain profile.
name: table_low_left_first
robot: jvrc1
backend: {type: pybullet}

environment:
  floor: {type: plane, surface: ground}
  bench:
    type: box
    size: [0.6, 1.2, 0.04]            # top at z = 0.68 m, front edge at x = 0.30 m
    pose: {xyz: [0.60, 0.05, 0.66]}
    surfaces: [{name: bench_top, face: +z}]

links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {human: rh}
  left_hand: {human: lh}

motion:
  type: keyframes
  end: 12.0
  links:
    lh:
      - {t: 0.0, xyz: [0.08, 0.35, 0.71]}
      - {t: 0.5, xyz: [0.08, 0.35, 0.71]}
      - {t: 2.0, xyz: [0.38, 0.26, 0.76]}
      - {t: 3.0, xyz: [0.38, 0.26, 0.68]}    # on the bench
      - {t: 7.5, xyz: [0.38, 0.26, 0.68]}    # lifts off
      - {t: 8.5, xyz: [0.36, 0.28, 0.77]}
      - {t: 10.0, xyz: [0.08, 0.35, 0.71]}
    rh:
      - {t: 0.0, xyz: [0.08, -0.35, 0.71]}
      - {t: 3.0, xyz: [0.08, -0.35, 0.71]}
      - {t: 4.5, xyz: [0.38, -0.20, 0.76]}
      - {t: 5.5, xyz: [0.38, -0.20, 0.68]}   # on the bench
      - {t: 9.5, xyz: [0.38, -0.20, 0.68]}   # lifts off
      - {t: 10.5, xyz: [0.36, -0.22, 0.77]}
      - {t: 12.0, xyz: [0.08, -0.35, 0.71]}

events:
  - {link: left_hand, surface: bench_top, t: 3.0, type: enter}
  - {link: right_hand, surface: bench_top, t: 5.5, type: enter}
  - {link: left_hand, surface: bench_top, t: 7.5, type: leave}
  - {link: right_hand, surface: bench_top, t: 9.5, type: leave}

gain_profiles:
  paper:
    init: {stiffness: 5, weight: 100}
    track: {stiffness: 40, weight: 1000}
    stabilize: {stiffness: 20, weight: 1000, normal_weight: 5000}
gains: paper

collisions:
  - {body1: R_WRIST_Y_S, body2: bench, d_i: 0.05, d_s: 0.01, xi: 0.3}
  - {body1: L_WRIST_Y_S, body2: bench, d_i: 0.05, d_s: 0.01, xi: 0.3}
  - {body1: R_ELBOW_P_S, body2: bench, d_i: 0.04, d_s: 0.005, xi: 0.3}
  - {body1: L_ELBOW_P_S, body2: bench, d_i: 0.04, d_s: 0.005, xi: 0.3}
  - {body1: R_HIP_Y_S, body2: bench, d_i: 0.05, d_s: 0.01, xi: 0.3}
  - {body1: L_HIP_Y_S, body2: bench, d_i: 0.05, d_s: 0.01, xi: 0.3}
