# CartPole-v1 trained with Stable-Baselines3's PPO (pip install 'navdoe[sb3]'): which of
# learning rate, discount and entropy bonus matter? Run it from the repository root:
#   doe run examples/cartpole_sb3/study.yaml
name: cartpole-sb3
seed: 11
trainer: "cartpole_ppo:train"   # examples/cartpole_sb3/cartpole_ppo.py
factors:
  lr:       {low: 0.0001, high: 0.001, path: ppo.learning_rate}
  gamma:    {low: 0.9, high: 0.99, path: ppo.gamma}
  ent_coef: {low: 0.0, high: 0.01, path: ppo.ent_coef}
design: {type: full, replicates: 2}
base:
  ppo: {n_steps: 256, batch_size: 64}
  total_timesteps: 20000
  eval_episodes: 20
analysis: {response: mean_return}
