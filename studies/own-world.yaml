# Your own world in a study: agents train in the `train` room as in every study, are evaluated on
# `test`, and the probe `world` then drives each one, under the map planner and the shield, along
# the 20 drawn start-goal pairs of the TurtleBot3 world's SLAM map and through the Gazebo pillar
# field (examples/worlds/, made with `doe scenario import`; paths from the folder doe runs in,
# the repository's top). The study analyses world_success_rate: which weights make a navigator
# that holds in the user's own rooms. A 2^(5-2) resolution III fraction over the five weights
# (D = AB, E = AC), 8 trainings of 150,000 steps, 100 probe episodes a world.
name: own-world
seed: 11
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}
  a2: {low: 1, high: 20, path: reward.a2}
  a3: {low: 0.01, high: 0.5, path: reward.a3}
  a4: {low: 1, high: 2, path: reward.a4}
  a5: {low: 0.1, high: 2, path: reward.a5}
design:
  type: fractional
  generators: ["D = AB", "E = AC"]
base:
  scenario: {train: train, eval: test}
  train: {total_steps: 150000}
  eval: {episodes: 200, repeats: 2}
  probes:
    world:
      scenarios: [examples/worlds/turtlebot3_world.yaml, examples/worlds/pillar_field.yaml]
      episodes: 100
analysis:
  response: world_success_rate
run:
  pack: 4
