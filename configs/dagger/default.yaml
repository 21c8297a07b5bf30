# The default run, sized for a 2-core laptop (about 15 minutes; the shipped policy was trained with
# this config: docs/training.md). Every field of primer_il.dagger.DaggerConfig, equal to its
# defaults (tests/primer_il/test_dagger_defaults.py).
rounds: 12
episodes_per_round: 12  # over 8 parallel envs, 2 per variant of mix=paper (the default mix)
parallel_envs: 8
beta_schedule: linear
beta_rounds: 4          # beta: 1, 0.75, 0.5, 0.25, then 0
beta_decay: 0.5         # the exponential schedule's factor (unused by the linear one)
epochs: 20              # passes over all data so far, each round
batch_size: 64
lr: 1.0e-3
lr_schedule: cosine    # each round decays 1e-3 -> 1e-5 (fits the aggregated data better than constant)
lr_min: 1.0e-5
weight_decay: 0.0
alpha: 70.0             # yaw weight of the loss (applied)
pos_weight: 200.0       # position weight of the loss (1 is the paper's; 200 fits better, flight gain within run spread: primer_il/dagger.py)
mirror_prob: 0.5        # y -> -y reflection of frame f, an exact symmetry (primer_il/augment.py)
eval_episodes: 50       # held-out validation episodes per round (about 5 s each round); they pick policy.pt
eval_seed: 1000000000   # held-out seeds start here
shrink: false           # the selection's shrink repair in the student's rollouts and validation
refine: false           # the selection's local search in them (the shipped policy was trained without it)
refit_epochs: 0         # > 0: also fit a fresh network on all rounds' data, that many passes -> refit.pt
