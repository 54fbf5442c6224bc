# CartPole-v1 trained with navdoe's DQN: which of learning rate, discount and target-network
# rate matter for the greedy policy's return? Run it from the repository root:
#   doe run examples/cartpole_dqn/study.yaml
name: cartpole-dqn
seed: 7
trainer: "cartpole_dqn_trainer:train"   # examples/cartpole_dqn/cartpole_dqn_trainer.py
factors:
  lr:    {low: 0.0003, high: 0.003, path: dqn.lr}
  gamma: {low: 0.9, high: 0.99, path: dqn.gamma}
  tau:   {low: 0.005, high: 0.05, path: dqn.tau}
design: {type: full, replicates: 2}
base:
  dqn: {hidden: [64, 64], batch_size: 64, buffer_size: 20000, learning_starts: 500,
        train_every: 4, reward_scale: 1.0, eps_fraction: 0.3}
  train: {total_steps: 20000, num_envs: 4}
  eval: {episodes: 20}
analysis: {response: mean_return}
