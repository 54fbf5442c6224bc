# The half fraction with genuine replication: 3 independent training seeds per design point and
# 2 center-point trainings per replicate, each replicate run as one block.
# (16 + 2) x 3 = 54 trainings. The error term then holds the seed-to-seed variance (not only the
# evaluation noise of one agent), and the center points test for curvature.
name: robust
seed: 2024
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}
  a2: {low: 1, high: 20, path: reward.a2}
  a3: {low: 0.01, high: 0.5, path: reward.a3}
  a4: {low: 1, high: 2, path: reward.a4}
  a5: {low: 0.1, high: 2, path: reward.a5}
design:
  type: fractional
  generators: ["E = ABCD"]
  center_points: 2
  replicates: 3
  blocks: true
base:
  scenario: {train: train, eval: test}
analysis:
  alpha: 0.05
run:
  pack: 27   # agents trained together in one process: faster per agent, same results (2 packs)
