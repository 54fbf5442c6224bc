# The study to run first: about 3 minutes on 2 cores for `doe run` (1 more for `doe report`), and
# its agents learn (success rates that differ between design points). A 2^(5-2) resolution III
# fraction over all five weights (D = AB, E = AC): 8 trainings of 150,000 steps in 2 packs of 4,
# each agent evaluated 2 x 200 episodes on the unseen `test` room. Main effects are aliased with
# two-factor interactions: a first look, not the paper's study.
name: first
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
run:
  pack: 4    # 2 packs, one per core
