# warehouse: imported from warehouse.world (Gazebo: 10 boxes, 2 cylinders); coordinates in the file's frame (the map frame of RViz)
name: warehouse
description: 'warehouse.world (Gazebo: 10 boxes, 2 cylinders)'
arena:
  width: 7.203
  height: 5.202
  origin: [-0.102, -0.101]
static:
- type: rect
  min: [-0.1, -0.1]
  max: [7.1, 0.0]
- type: rect
  min: [-0.1, 5.0]
  max: [7.1, 5.1]
- type: rect
  min: [-0.1, 0.0]
  max: [0.0, 5.0]
- type: rect
  min: [7.0, 0.0]
  max: [7.1, 5.0]
- type: rect
  min: [1.7, 1.2]
  max: [4.7, 1.6]
- type: rect
  min: [1.7, 3.4]
  max: [4.7, 3.8]
- type: polygon
  points:
  - [5.508494, 0.658494]
  - [5.941507, 0.908494]
  - [5.691507, 1.341507]
  - [5.258494, 1.091507]
- type: polygon
  points:
  - [6.02929, 2.146447]
  - [6.453554, 2.570711]
  - [6.170711, 2.853553]
  - [5.746447, 2.429289]
- type: polygon
  points:
  - [5.250582, 3.879572]
  - [5.720428, 4.050582]
  - [5.549418, 4.520428]
  - [5.079572, 4.349418]
- type: polygon
  points:
  - [0.909927, 2.192775]
  - [1.319503, 2.479563]
  - [1.090073, 2.807224]
  - [0.680497, 2.520436]
- type: circle
  center: [2.4, 2.5]
  radius: 0.12
- type: circle
  center: [4.0, 2.5]
  radius: 0.12
pairs:
- start: [2.27, 4.27]
  goal: [3.72, 2.27]
- start: [3.07, 2.57]
  goal: [4.47, 0.92]
- start: [6.07, 1.62]
  goal: [3.92, 0.32]
- start: [5.77, 0.42]
  goal: [2.27, 0.27]
- start: [5.02, 0.77]
  goal: [1.62, 4.32]
- start: [6.02, 3.12]
  goal: [1.27, 4.52]
- start: [3.12, 2.52]
  goal: [5.92, 3.27]
- start: [0.87, 4.72]
  goal: [4.52, 3.02]
- start: [5.32, 3.07]
  goal: [2.97, 2.17]
- start: [4.27, 2.82]
  goal: [2.02, 4.62]
- start: [1.47, 1.42]
  goal: [0.67, 4.37]
- start: [5.12, 3.22]
  goal: [0.97, 0.22]
- start: [6.67, 1.97]
  goal: [2.22, 4.42]
- start: [1.67, 2.82]
  goal: [2.67, 0.27]
- start: [1.32, 3.87]
  goal: [4.97, 3.02]
- start: [0.52, 4.27]
  goal: [3.57, 0.67]
- start: [5.12, 0.47]
  goal: [3.97, 4.42]
- start: [2.97, 0.27]
  goal: [4.37, 3.07]
- start: [1.37, 0.47]
  goal: [4.57, 2.17]
- start: [3.37, 2.37]
  goal: [0.77, 1.97]
