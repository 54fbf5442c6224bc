# office: imported from office.world (Gazebo: 12 boxes, 2 cylinders); coordinates in the file's frame (the map frame of RViz)
name: office
description: 'office.world (Gazebo: 12 boxes, 2 cylinders)'
arena:
  width: 6.203
  height: 5.202
  origin: [-0.102, -0.101]
static:
- type: rect
  min: [-0.1, -0.1]
  max: [6.1, 0.0]
- type: rect
  min: [-0.1, 5.0]
  max: [6.1, 5.1]
- type: rect
  min: [-0.1, 0.0]
  max: [0.0, 5.0]
- type: rect
  min: [6.0, 0.0]
  max: [6.1, 5.0]
- type: rect
  min: [1.95, 0.0]
  max: [2.05, 3.0]
- type: rect
  min: [1.95, 3.9]
  max: [2.05, 5.0]
- type: rect
  min: [2.0, 2.45]
  max: [4.0, 2.55]
- type: rect
  min: [4.9, 2.45]
  max: [6.0, 2.55]
- type: polygon
  points:
  - [0.481742, 0.829109]
  - [1.447668, 1.087928]
  - [1.318259, 1.570891]
  - [0.352333, 1.312072]
- type: polygon
  points:
  - [0.531823, 3.74247]
  - [1.256869, 3.404376]
  - [1.468178, 3.85753]
  - [0.743132, 4.195624]
- type: polygon
  points:
  - [3.652528, 0.749609]
  - [4.834297, 0.957987]
  - [4.747473, 1.450391]
  - [3.565704, 1.242013]
- type: polygon
  points:
  - [3.215977, 3.519234]
  - [3.905417, 4.097743]
  - [3.584023, 4.480765]
  - [2.894583, 3.902256]
- type: circle
  center: [5.2, 4.0]
  radius: 0.15
- type: circle
  center: [0.4, 2.4]
  radius: 0.12
pairs:
- start: [4.22, 4.22]
  goal: [4.97, 2.07]
- start: [4.17, 2.72]
  goal: [5.72, 0.67]
- start: [3.52, 1.72]
  goal: [0.37, 0.37]
- start: [5.42, 0.42]
  goal: [2.47, 0.27]
- start: [2.72, 0.87]
  goal: [2.97, 4.32]
- start: [5.12, 3.17]
  goal: [1.57, 4.47]
- start: [1.37, 2.67]
  goal: [3.67, 3.02]
- start: [0.62, 4.72]
  goal: [2.82, 3.22]
- start: [4.72, 3.12]
  goal: [1.02, 2.12]
- start: [0.57, 2.92]
  goal: [4.27, 4.57]
- start: [2.27, 1.62]
  goal: [3.92, 4.42]
- start: [1.62, 3.27]
  goal: [0.77, 0.22]
- start: [1.32, 2.02]
  goal: [4.57, 4.47]
- start: [4.27, 2.87]
  goal: [1.17, 0.27]
- start: [2.37, 3.62]
  goal: [0.27, 3.02]
- start: [1.27, 4.22]
  goal: [3.42, 0.62]
- start: [5.02, 0.47]
  goal: [4.27, 4.42]
- start: [2.97, 0.27]
  goal: [1.97, 3.22]
- start: [1.52, 0.47]
  goal: [4.72, 2.22]
- start: [1.72, 2.42]
  goal: [5.32, 2.07]
