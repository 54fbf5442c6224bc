# pillar_field: imported from pillar_field.world (Gazebo: 4 boxes, 24 cylinders); coordinates in the file's frame (the map frame of RViz)
name: pillar_field
description: 'pillar_field.world (Gazebo: 4 boxes, 24 cylinders)'
arena:
  width: 5.203
  height: 5.202
  origin: [-0.102, -0.101]
static:
- type: rect
  min: [-0.1, -0.1]
  max: [5.1, 0.0]
- type: rect
  min: [-0.1, 5.0]
  max: [5.1, 5.1]
- type: rect
  min: [-0.1, 0.0]
  max: [0.0, 5.0]
- type: rect
  min: [5.0, 0.0]
  max: [5.1, 5.0]
- type: circle
  center: [3.9905, 3.5345]
  radius: 0.1238
- type: circle
  center: [1.7389, 3.9227]
  radius: 0.0958
- type: circle
  center: [1.7565, 1.6637]
  radius: 0.1128
- type: circle
  center: [2.2911, 2.5173]
  radius: 0.0978
- type: circle
  center: [4.335, 1.4316]
  radius: 0.1236
- type: circle
  center: [2.9296, 0.759]
  radius: 0.0912
- type: circle
  center: [1.548, 0.6592]
  radius: 0.1148
- type: circle
  center: [3.2322, 1.3584]
  radius: 0.0935
- type: circle
  center: [0.62, 3.7503]
  radius: 0.1059
- type: circle
  center: [0.9738, 2.6537]
  radius: 0.1319
- type: circle
  center: [3.8995, 1.9771]
  radius: 0.1155
- type: circle
  center: [4.313, 2.8408]
  radius: 0.1066
- type: circle
  center: [3.0182, 3.1626]
  radius: 0.1224
- type: circle
  center: [2.5897, 3.9092]
  radius: 0.11
- type: circle
  center: [4.0656, 0.7924]
  radius: 0.1166
- type: circle
  center: [0.6597, 1.5517]
  radius: 0.0821
- type: circle
  center: [2.0369, 3.2837]
  radius: 0.1419
- type: circle
  center: [4.3575, 4.1421]
  radius: 0.1305
- type: circle
  center: [3.4948, 4.3834]
  radius: 0.0896
- type: circle
  center: [2.6024, 1.6746]
  radius: 0.0986
- type: circle
  center: [3.225, 2.2048]
  radius: 0.1307
- type: circle
  center: [0.6192, 0.7366]
  radius: 0.103
- type: circle
  center: [0.6414, 4.3999]
  radius: 0.0886
- type: circle
  center: [2.2215, 1.0329]
  radius: 0.0947
pairs:
- start: [2.22, 4.22]
  goal: [1.92, 2.02]
- start: [3.42, 2.57]
  goal: [4.52, 0.87]
- start: [3.32, 1.67]
  goal: [0.87, 0.37]
- start: [3.07, 0.42]
  goal: [0.72, 0.37]
- start: [4.57, 0.97]
  goal: [0.92, 4.27]
- start: [4.67, 3.17]
  goal: [3.12, 4.47]
- start: [4.72, 2.52]
  goal: [2.67, 3.07]
- start: [1.42, 4.72]
  goal: [3.42, 2.62]
- start: [2.37, 3.12]
  goal: [1.22, 1.32]
- start: [0.67, 2.82]
  goal: [4.72, 4.62]
- start: [1.27, 1.47]
  goal: [2.52, 4.42]
- start: [4.67, 3.27]
  goal: [0.72, 0.22]
- start: [2.77, 2.07]
  goal: [4.07, 4.57]
- start: [3.12, 2.77]
  goal: [4.62, 0.22]
- start: [0.27, 3.77]
  goal: [4.67, 3.17]
- start: [1.02, 4.22]
  goal: [3.42, 0.62]
- start: [3.32, 0.47]
  goal: [1.72, 4.47]
- start: [1.62, 0.27]
  goal: [3.47, 3.27]
- start: [4.47, 0.42]
  goal: [1.17, 2.22]
- start: [4.67, 2.42]
  goal: [0.27, 2.17]
