# expect: 17:9 no_such_recording.mvnx: no such file
robot: jvrc1
backend: {type: kinematic}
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
  right_hand: {human: RightHand}
motion:
  type: file
  file: no_such_recording.mvnx
