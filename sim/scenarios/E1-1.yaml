# Maze E1, 5.0 x 3.0 m: 10 obstacles + the 4 arena walls; a centre barrier with passages A
# (bottom), B (middle), C (top). All three passages open (the direct route takes B).
name: E1-1
description: "Maze E1: centre barrier with passages A (bottom), B, C (top) open"
arena: {width: 5.0, height: 3.0}
start: [0.5, 0.5]
goal: [4.5, 2.5]
static:
  - {type: rect, min: [2.4, 0.5], max: [2.55, 1.25]}   # centre barrier, lower block (passage A below it)
  - {type: rect, min: [2.4, 1.75], max: [2.55, 2.45]}   # centre barrier, upper block (passage B below it, C above it)
  - {type: rect, min: [1.2, 1.0], max: [1.35, 3.0]}   # wall hanging from the top, pass under it
  - {type: rect, min: [0.0, 1.6], max: [0.7, 1.75]}   # shelf on the left wall
  - {type: rect, min: [1.7, 0.0], max: [2.0, 0.3]}   # block on the bottom wall
  - {type: rect, min: [1.75, 1.55], max: [2.05, 2.1]}   # block left of the barrier
  - {type: rect, min: [3.2, 0.0], max: [3.35, 1.9]}   # wall standing on the bottom, pass over it
  - {type: rect, min: [3.9, 1.0], max: [4.05, 3.0]}   # wall hanging from the top, pass under it
  - {type: rect, min: [4.5, 1.45], max: [5.0, 1.6]}   # shelf on the right wall
  - {type: rect, min: [2.95, 0.9], max: [3.2, 1.2]}   # block on the first wall, 0.4 m from the barrier
