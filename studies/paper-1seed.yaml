# The original study exactly as it was run: a 2^5 full factorial over the reward weights a1..a5 of
# Eq. (1) (docs/reward.md), ONE training seed per design point (32 trainings), each agent trained on
# `train` and evaluated on the unseen `test` scenario with TrainConfig's protocol (3 repeats x 1000
# episodes). Its error term is only the seed noise of 32 single agents: studies/paper.yaml (the
# default) replicates it. Budgets (dqn, train, eval) are TrainConfig's defaults.
name: paper-1seed
seed: 2024
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}   # distance to goal
  a2: {low: 1, high: 20, path: reward.a2}       # progress to goal (+100 at the goal)
  a3: {low: 0.01, high: 0.5, path: reward.a3}   # closeness to obstacles
  a4: {low: 1, high: 2, path: reward.a4}        # moving away from obstacles
  a5: {low: 0.1, high: 2, path: reward.a5}      # time penalty
design:
  type: full
  replicates: 1
  randomize: true
base:
  scenario: {train: train, eval: test}
analysis:
  alpha: 0.05
run:
  pack: 16   # agents trained together in one process: faster per agent, same results (2 packs)
