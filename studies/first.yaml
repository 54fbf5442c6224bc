# The study to run first: about 2 minutes on 2 cores for `doe run` (100-121 s on a quiet machine;
# expect up to twice that beside other work), 11 s more for `doe report`. A 2^(5-2) resolution III
# fraction over all five weights (D = AB, E = AC), each of its 8 points trained with 2 seeds:
# 16 trainings of 150,000 steps in 2 packs of 8, each agent evaluated 2 x 200 episodes on the
# unseen `test` room. The two seeds per point give the analysis an error term (the seed-to-seed
# variance, 8 df), so effects are judged by t tests; with one seed per point (8 trainings)
# Lenth's method found nothing at this budget, for study seeds 11, 12 and 13 alike. Main effects
# are aliased with two-factor interactions (a4 = a1:a2, a5 = a1:a3): a first look, not the
# paper's study.
# What it finds (study seed 11): a3 high makes the agents collapse (every a3 = 0.5 agent at
# 0-1.3 % for study seeds 11, 12 and 13); a3's effect is -53.1 points, p = 2e-7 (seeds 12, 13:
# -49.2, -49.8). The recommendation a = (0.5, 1, 0.01, 1, 0.1), the best observed point, is
# predicted at 87.7 %; its 3 confirmation agents (`doe confirm`, 42 s) reached 93, 44 and 87 %,
# mean 74.6 %: just below the prediction interval for a mean of 3 agents, [75.5, 94.3], as one
# seed of three half-collapsed. Mid-range is predicted at 2.3 %; 3 agents trained there reached
# 0, 0.8 and 3.5 %. Study seed 12 recommends the same point (predicted 81.7 %, confirmed 90.0 %),
# seed 13 a3 low alone, the rest mid-range (predicted 50.0 %, confirmed 40.8 %; its best
# observed point, the same a, confirmed 89.3 %).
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
  replicates: 2   # 2 training seeds per point: the error term
base:
  scenario: {train: train, eval: test}
  train: {total_steps: 150000}
  eval: {episodes: 200, repeats: 2}
run:
  pack: 8    # 2 packs, one per core
