# yaml-language-server: $schema=../docs/scenario.schema.json
# The paper's second experiment (Di Fava et al. 2016, section IV): standing on both feet, six contact
# changes of the hands with a table: right hand on, off, on again; left hand on, off; right hand off.
# The same experiment as table.yaml with the motion given as keyframes of the hand contact-surface centres in
# the robot's world instead of a recording (no motion file, events listed by hand).
name: table_keyframes
robot: jvrc1
backend: {type: pybullet, physics_dt: 0.001, control: torque}
dt: 0.005

environment:
  floor: {type: plane, height: 0.0, friction: 0.8, surface: ground}
  table:
    type: box
    size: [0.5, 1.0, 0.04]          # top at z = 0.72 m, front edge at x = 0.28 m
    pose: {xyz: [0.53, 0.0, 0.70]}
    friction: 0.7
    surfaces: [{name: table_top, face: +z}]

links:
  right_foot: {contact: ground, track: false}
  left_foot: {contact: ground, track: false}
  right_hand: {human: right_hand_ref}
  left_hand: {human: left_hand_ref}

motion:
  type: keyframes
  end: 18.5
  links:
    right_hand_ref:
      - {t: 0.0, xyz: [0.08, -0.35, 0.71]}
      - {t: 1.0, xyz: [0.08, -0.35, 0.71]}
      - {t: 2.5, xyz: [0.38, -0.22, 0.80]}
      - {t: 3.5, xyz: [0.38, -0.22, 0.72]}   # on the table
      - {t: 5.0, xyz: [0.38, -0.22, 0.72]}   # lifts off
      - {t: 6.5, xyz: [0.36, -0.24, 0.82]}
      - {t: 8.0, xyz: [0.38, -0.22, 0.80]}
      - {t: 9.0, xyz: [0.38, -0.22, 0.72]}   # on again
      - {t: 15.0, xyz: [0.38, -0.22, 0.72]}  # lifts off
      - {t: 16.0, xyz: [0.36, -0.24, 0.80]}
      - {t: 17.5, xyz: [0.08, -0.35, 0.71]}
    left_hand_ref:
      - {t: 0.0, xyz: [0.08, 0.35, 0.71]}
      - {t: 9.0, xyz: [0.08, 0.35, 0.71]}
      - {t: 10.5, xyz: [0.38, 0.22, 0.80]}
      - {t: 11.5, xyz: [0.38, 0.22, 0.72]}   # on the table
      - {t: 13.0, xyz: [0.38, 0.22, 0.72]}   # lifts off
      - {t: 14.0, xyz: [0.36, 0.24, 0.80]}
      - {t: 15.5, xyz: [0.08, 0.35, 0.71]}

events:
  - {link: right_hand, surface: table_top, t: 3.5, type: enter}
  - {link: right_hand, surface: table_top, t: 5.0, type: leave}
  - {link: right_hand, surface: table_top, t: 9.0, type: enter}
  - {link: left_hand, surface: table_top, t: 11.5, type: enter}
  - {link: left_hand, surface: table_top, t: 13.0, type: leave}
  - {link: right_hand, surface: table_top, t: 15.0, type: leave}

gains:
  init: {stiffness: 5, weight: 100}
  track: {stiffness: 40, weight: 1000}
  stabilize: {stiffness: 20, weight: 1000, normal_weight: 5000}
  com: {stiffness: 10, weight: 10000}
  posture: {stiffness: 1, weight: 1}

stabilize: {t_epsilon: 1.0, completion: {distance: 0.005, angle_deg: 3.0, timeout: 3.0}, handoff: 0.1}
init: {start: zero, lift: 0.05, tolerance: 0.01, timeout: 15.0, settle: 1.0}

collisions:
  - {body1: R_WRIST_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}   # off while the hand is placed / on it
  - {body1: L_WRIST_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}
  - {body1: R_ELBOW_Y_S, body2: table, d_i: 0.03, d_s: 0.002, xi: 0.3}  # wrist drum, just above the hand edge
  - {body1: L_ELBOW_Y_S, body2: table, d_i: 0.03, d_s: 0.002, xi: 0.3}
  - {body1: R_ELBOW_P_S, body2: table, d_i: 0.04, d_s: 0.005, xi: 0.3}  # forearms
  - {body1: L_ELBOW_P_S, body2: table, d_i: 0.04, d_s: 0.005, xi: 0.3}
  - {body1: R_HIP_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}
  - {body1: L_HIP_Y_S, body2: table, d_i: 0.05, d_s: 0.01, xi: 0.3}
self_collisions: robot

failure: {base_height_min: 0.5, tilt_max_deg: 30.0, unwanted_contact: true}
output: {dir: runs}
