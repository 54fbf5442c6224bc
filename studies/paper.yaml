# The default study (`make study`): the original 2^5 full factorial over the reward weights a1..a5
# of Eq. (1) (docs/reward.md), replicated: 3 independent training seeds per design point and 2
# centre-point trainings per replicate, each replicate one block: (32 + 2) x 3 = 102 trainings.
# The error term is the seed-to-seed variance of the trained agents (evaluation repeats are
# averaged within each agent, never counted as replicates); the centre points test for curvature.
# Each agent trains on `train` and is evaluated on the unseen `test` scenario with TrainConfig's
# protocol (3 repeats x 1000 episodes); budgets (dqn, train, eval) are TrainConfig's defaults.
# The original one-seed study is studies/paper-1seed.yaml.
name: paper
seed: 2024
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}   # distance to goal
  a2: {low: 1, high: 20, path: reward.a2}       # progress to goal (+100 at the goal)
  a3: {low: 0.01, high: 0.5, path: reward.a3}   # closeness to obstacles
  a4: {low: 1, high: 2, path: reward.a4}        # moving away from obstacles
  a5: {low: 0.1, high: 2, path: reward.a5}      # time penalty
design:
  type: full
  replicates: 3
  center_points: 2
  blocks: true
  randomize: true
base:
  scenario: {train: train, eval: test}
analysis:
  alpha: 0.05
run:
  pack: 17   # agents trained together in one process: faster per agent, same results; 102 jobs
             # in 6 packs, 3 per worker on 2 cores (x1.10 per agent over packs of 8: BENCHMARKS.md)
