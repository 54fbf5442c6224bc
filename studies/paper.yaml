# The default study (`make study`): the original 2^5 full factorial over the reward weights a1..a5
# of Eq. (1) (docs/reward.md), replicated: 3 independent training seeds per design point and 2
# centre-point trainings per replicate, each replicate one block: (32 + 2) x 3 = 102 trainings.
# The error term is the seed-to-seed variance of the trained agents (evaluation repeats are
# averaged within each agent, never counted as replicates); the centre points test for curvature.
# Each agent trains on `train` and is evaluated on the unseen `test` scenario with TrainConfig's
# protocol (3 repeats x 1000 episodes: success_rate, the original study's response); budgets (dqn,
# train, eval) are TrainConfig's defaults. The probe `maze` then drives it as the robot does (map
# planner + shield) through the unseen mazes E1-1 (static) and E2-4 (with moving obstacles),
# 50 episodes each: maze_success_rate, the response analysed and confirmed, since the weights
# that do best on `test` alone can fail the mazes (a1 high with a2 low: the agent orbits the goal;
# BENCHMARKS.md). The composite desirability of both responses is reported beside it.
# The original one-seed study, on `test` alone, is studies/paper-1seed.yaml.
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
  probes:
    maze: {scenarios: [E1-1, E2-4], episodes: 50}   # map planner + shield (the default); the
      # binomial SD of 100 pooled episodes (<= 5 points) is small beside the seed SD (~27)
analysis:
  alpha: 0.05
  response: maze_success_rate
  sigma: 27.5   # the seed-to-seed SD of maze_success_rate in `make study` at commit 1ef2b8d
                # (2026-12-17): `doe plan`'s power
  target_effect: 20
  responses:   # the composite desirability (Derringer-Suich): d = 0 at 50 %, 1 at 100 %
    - {name: maze_success_rate, goal: maximize, lower: 50, upper: 100}
    - {name: success_rate, goal: maximize, lower: 50, upper: 100}
    # learn or collapse: the share of a point's agents that learned (final rolling training
    # success >= analysis.learned_threshold, 50 %), a binomial response of learned agents out
    # of agents; and how fast, the area under the training success curve (0.2-69 % in the
    # fresh-clone study of 2026-12-25, commit 85426f1)
    - {name: learned_success_rate, goal: maximize, lower: 50, upper: 100}
    - {name: train_success_auc, goal: maximize, lower: 10, upper: 60}
run:
  pack: 17   # agents trained together in one process: faster per agent, same results; 102 jobs
             # in 6 packs, 3 per worker on 2 cores (x1.10 per agent over packs of 8: BENCHMARKS.md)
