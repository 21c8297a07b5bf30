# A smoke run (tests, CI): two rounds of two short episodes.
rounds: 2
episodes_per_round: 2
parallel_envs: 2
beta_rounds: 1
epochs: 1
batch_size: 64
eval_episodes: 1
