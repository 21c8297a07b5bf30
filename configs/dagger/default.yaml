# The default run (sized for a 2-core laptop, under 45 minutes).
rounds: 8
episodes_per_round: 40
parallel_envs: 8
beta_schedule: linear
beta_rounds: 4          # beta: 1, 0.75, 0.5, 0.25, 0, ...
epochs: 10              # passes over all data so far, each round
batch_size: 256
lr: 1.0e-3
alpha: 70.0             # yaw weight of the loss (applied)
eval_episodes: 20
eval_seed: 1000000000   # held-out seeds start here
