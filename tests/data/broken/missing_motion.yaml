# expect: 2:1 missing required field 'motion'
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
