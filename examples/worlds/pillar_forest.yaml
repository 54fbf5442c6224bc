# pillar_forest: imported from pillar_forest.world (Gazebo: 4 boxes, 40 cylinders); coordinates in the file's frame (the map frame of RViz)
name: pillar_forest
description: 'pillar_forest.world (Gazebo: 4 boxes, 40 cylinders)'
arena:
  width: 6.203
  height: 6.202
  origin: [-0.102, -0.101]
static:
- type: rect
  min: [-0.1, -0.1]
  max: [6.1, 0.0]
- type: rect
  min: [-0.1, 6.0]
  max: [6.1, 6.1]
- type: rect
  min: [-0.1, 0.0]
  max: [0.0, 6.0]
- type: rect
  min: [6.0, 0.0]
  max: [6.1, 6.0]
- type: circle
  center: [5.3361, 2.1309]
  radius: 0.1029
- type: circle
  center: [4.7495, 2.4849]
  radius: 0.1352
- type: circle
  center: [2.3919, 1.1218]
  radius: 0.1107
- type: circle
  center: [1.7655, 1.8409]
  radius: 0.1135
- type: circle
  center: [1.5262, 4.5108]
  radius: 0.0929
- type: circle
  center: [1.8331, 3.4346]
  radius: 0.1096
- type: circle
  center: [3.6984, 4.9562]
  radius: 0.1223
- type: circle
  center: [2.3802, 1.9621]
  radius: 0.0905
- type: circle
  center: [1.4595, 2.4904]
  radius: 0.0812
- type: circle
  center: [3.5585, 2.7716]
  radius: 0.1075
- type: circle
  center: [1.6832, 1.2596]
  radius: 0.1225
- type: circle
  center: [5.2042, 4.0637]
  radius: 0.0836
- type: circle
  center: [4.1792, 2.0987]
  radius: 0.1152
- type: circle
  center: [3.3101, 3.9737]
  radius: 0.1157
- type: circle
  center: [3.6272, 1.0302]
  radius: 0.0969
- type: circle
  center: [0.9096, 2.3866]
  radius: 0.098
- type: circle
  center: [2.9463, 0.9424]
  radius: 0.1083
- type: circle
  center: [2.0717, 4.3531]
  radius: 0.1018
- type: circle
  center: [3.5384, 1.8554]
  radius: 0.1482
- type: circle
  center: [1.0619, 3.2782]
  radius: 0.1246
- type: circle
  center: [4.4623, 3.5224]
  radius: 0.13
- type: circle
  center: [0.6975, 0.9722]
  radius: 0.0917
- type: circle
  center: [0.7047, 3.8533]
  radius: 0.1105
- type: circle
  center: [4.3219, 4.2367]
  radius: 0.1099
- type: circle
  center: [0.7136, 1.5215]
  radius: 0.0846
- type: circle
  center: [3.0732, 5.1014]
  radius: 0.1375
- type: circle
  center: [4.4515, 5.1251]
  radius: 0.1103
- type: circle
  center: [4.9959, 0.8782]
  radius: 0.0913
- type: circle
  center: [0.667, 4.6352]
  radius: 0.084
- type: circle
  center: [4.1781, 2.7021]
  radius: 0.1251
- type: circle
  center: [2.758, 4.4101]
  radius: 0.1393
- type: circle
  center: [0.8904, 5.2176]
  radius: 0.0957
- type: circle
  center: [2.9694, 2.5915]
  radius: 0.086
- type: circle
  center: [2.8516, 3.4487]
  radius: 0.1029
- type: circle
  center: [5.121, 5.2565]
  radius: 0.1334
- type: circle
  center: [4.4662, 1.0001]
  radius: 0.1014
- type: circle
  center: [5.1329, 3.0243]
  radius: 0.144
- type: circle
  center: [2.3652, 2.6525]
  radius: 0.1044
- type: circle
  center: [1.3542, 3.9308]
  radius: 0.094
- type: circle
  center: [4.775, 1.7544]
  radius: 0.1183
pairs:
- start: [0.47, 5.17]
  goal: [3.52, 3.22]
- start: [3.12, 3.12]
  goal: [4.02, 0.92]
- start: [0.22, 1.72]
  goal: [5.62, 0.32]
- start: [0.77, 0.47]
  goal: [4.92, 0.27]
- start: [1.97, 0.87]
  goal: [0.22, 5.27]
- start: [3.82, 3.92]
  goal: [2.42, 5.47]
- start: [4.62, 3.07]
  goal: [1.02, 3.77]
- start: [0.27, 5.72]
  goal: [4.22, 3.87]
- start: [3.87, 3.82]
  goal: [0.67, 2.07]
- start: [2.17, 3.42]
  goal: [1.42, 5.67]
- start: [4.32, 1.52]
  goal: [4.02, 5.27]
- start: [2.47, 4.07]
  goal: [0.87, 0.22]
- start: [2.07, 2.32]
  goal: [3.27, 5.47]
- start: [3.67, 3.37]
  goal: [3.17, 0.27]
- start: [4.02, 4.67]
  goal: [5.52, 3.07]
- start: [2.02, 5.12]
  goal: [4.32, 0.62]
- start: [0.52, 0.52]
  goal: [2.37, 5.37]
- start: [2.97, 0.27]
  goal: [4.27, 3.87]
- start: [2.72, 0.47]
  goal: [5.57, 2.92]
- start: [3.82, 2.97]
  goal: [0.47, 2.02]
