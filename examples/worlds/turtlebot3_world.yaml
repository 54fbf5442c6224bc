# turtlebot3_world: imported from map.yaml (map_server, 0.05 m cells, unknown cells as obstacles); coordinates in the file's frame (the map frame of RViz)
name: turtlebot3_world
description: map.yaml (map_server, 0.05 m cells, unknown cells as obstacles)
arena:
  width: 5.55
  height: 5.2
  origin: [-2.9, -2.55]
static:
- type: grid
  image: turtlebot3_world.grid.png
  resolution: 0.05
  origin: [-2.9, -2.55]
pairs:
- start: [1.13, 1.53]
  goal: [-1.17, -0.42]
- start: [-2.12, 0.08]
  goal: [1.63, -1.32]
- start: [-0.32, -0.67]
  goal: [1.78, -1.12]
- start: [-0.97, -1.82]
  goal: [1.68, -1.67]
- start: [-1.27, -1.42]
  goal: [-0.02, 1.68]
- start: [-1.32, 0.58]
  goal: [0.48, 1.78]
- start: [-1.62, 0.03]
  goal: [1.28, 0.53]
- start: [-0.67, 2.12]
  goal: [2.13, -0.07]
- start: [-1.12, 0.53]
  goal: [1.63, -0.57]
- start: [2.18, 0.28]
  goal: [-0.37, 2.03]
- start: [-1.57, -0.77]
  goal: [1.38, 1.68]
- start: [-0.37, 0.63]
  goal: [-0.67, -2.28]
- start: [-1.17, -0.42]
  goal: [0.28, 1.88]
- start: [-0.37, 0.28]
  goal: [0.18, -2.22]
- start: [0.68, 1.03]
  goal: [-1.82, -0.27]
- start: [0.08, 1.53]
  goal: [-0.42, -1.72]
- start: [0.13, -1.78]
  goal: [-1.07, 1.83]
- start: [0.83, -2.17]
  goal: [-0.87, 0.68]
- start: [0.33, -1.82]
  goal: [0.28, 0.33]
- start: [-2.47, -0.07]
  goal: [0.68, -0.42]
