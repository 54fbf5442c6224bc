# A reduced budget of the default problem for `doe compare`: paper-half's five
# weights in a 2^(5-2) resolution III screen (8 trainings) of 100k steps each, evaluated
# 2 x 200 episodes. The sequential DoE route adds face-centred axial points over the screen's
# active factors (2 per factor + 2 center runs: 6 with two factors); TPE and random search get
# as many trainings as it spent (14); every recommendation is confirmed by 3 agents. About 51
# trainings: some 1.5 hours on two shared cores (`--doe-route screen`: 33, under an hour).
name: compare-small
seed: 2024
factors:
  a1: {low: 0.01, high: 0.5, path: reward.a1}
  a2: {low: 1, high: 20, path: reward.a2}
  a3: {low: 0.01, high: 0.5, path: reward.a3}
  a4: {low: 1, high: 2, path: reward.a4}
  a5: {low: 0.1, high: 2, path: reward.a5}
design:
  type: fractional
  resolution: 3
base:
  scenario: {train: train, eval: test}
  train: {total_steps: 100000}
  eval: {episodes: 200, repeats: 2}
run:
  pack: 4
