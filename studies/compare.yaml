# The default study's problem for `doe compare --repeats 3`: its five weights on their ranges,
# its response (maze_success_rate: the probe `maze` drives each agent through the unseen mazes
# E1-1 and E2-4 under the map planner and shield, 50 episodes each), at studies/first.yaml's
# budget: the 2^(5-2) screen with 2 training seeds per point (16 trainings of 150,000 steps),
# whose seed-to-seed error term finds a3 in every study seed tried (BENCHMARKS.md, "The first
# study"). Half the default's steps: most agents that learn by 300,000 steps have learned by
# 150,000 (the default study's learning curves), so the weights' ranking holds while a
# comparison of three methods and their confirmations stays near 10 minutes on 2 cores.
name: compare
seed: 2026
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}
  a2: {low: 1, high: 20, path: reward.a2}
  a3: {low: 0.01, high: 0.5, path: reward.a3}
  a4: {low: 1, high: 2, path: reward.a4}
  a5: {low: 0.1, high: 2, path: reward.a5}
design:
  type: fractional
  generators: ["D = AB", "E = AC"]
  replicates: 2
base:
  scenario: {train: train, eval: test}
  train: {total_steps: 150000}
  eval: {episodes: 200, repeats: 2}
  probes:
    maze: {scenarios: [E1-1, E2-4], episodes: 50}
analysis:
  response: maze_success_rate
run:
  pack: 8
