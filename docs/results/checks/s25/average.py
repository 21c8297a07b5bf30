"""Average the weights of several DAgger checkpoints of one run into one policy file.

    python docs/results/checks/s25/average.py OUT.pt CHECKPOINT ...

Every checkpoint must hold the same policy config. The float tensors are averaged element-wise
(the rounds fine-tune one another's weights, so they lie close together); the result is saved
with :func:`primer_il.checkpoint.save` and loads like any ``policy.pt``.
"""

import sys

import torch

from primer_il import checkpoint

out, paths = sys.argv[1], sys.argv[2:]
if len(paths) < 2:
    raise SystemExit("give at least two checkpoints to average")
policies = [checkpoint.load_policy(p) for p in paths]
configs = {repr(p.config) for p in policies}
if len(configs) != 1:
    raise SystemExit(f"the checkpoints hold different policy configs: {sorted(configs)}")
states = [p.state_dict() for p in policies]
mean = {
    k: torch.stack([s[k] for s in states]).mean(0) if states[0][k].is_floating_point() else states[0][k]
    for k in states[0]
}
policy = policies[0]
policy.load_state_dict(mean)
checkpoint.save(out, policy, averaged=list(paths))
print(f"{out}: the mean of {len(paths)} checkpoints")
