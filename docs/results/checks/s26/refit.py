"""Exploratory: a fresh network fitted once on a run's aggregated DAgger data.

    python docs/results/checks/s26/refit.py RUN_DIR ROUNDS OUT.pt [EPOCHS]

DAgger (``primer_il.dagger``) keeps one network and one Adam optimizer for the whole run and
trains them further each round (``dagger.epochs`` passes over all data so far, the learning rate
decaying from ``dagger.lr`` within each round). This fits a network from its initialization
instead, once, on the shards of rounds ``0 .. ROUNDS-1`` of ``RUN_DIR``, with the run's own
settings (its ``.hydra/config.yaml``: the policy, the loss weights, the batch, the schedule; the
input normalization from round 0's data, as DAgger fixes it) and ``EPOCHS`` passes (default
the run's ``dagger.epochs``). The result is a checkpoint for ``primer_il.regret`` and the
flights; nothing here flies or labels.
"""

import sys
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from primer_il import checkpoint
from primer_il.config import settings_from
from primer_il.dataset import ShardStore
from primer_il.policy import StudentPolicy
from primer_il.trainer import fit, labeled_tensors

run, rounds, out = Path(sys.argv[1]), int(sys.argv[2]), Path(sys.argv[3])
settings, _, _ = settings_from(OmegaConf.load(run / ".hydra" / "config.yaml"))
d = settings.dagger
epochs = int(sys.argv[4]) if len(sys.argv) > 4 else d.epochs
store = ShardStore(run / "shards")
entries = [e for e in store.entries() if e["round"] < rounds]
if len(entries) != rounds:
    raise SystemExit(f"{run} has {len(entries)} of the {rounds} rounds asked for")
shards = [store.read(e) for e in entries]
data = labeled_tensors({k: np.concatenate([s[k] for s in shards]) for k in shards[0]})
first = labeled_tensors(shards[0])
torch.manual_seed(settings.seed)
torch.set_num_threads(1)
policy = StudentPolicy(settings.policy)
slots = torch.cat([first["obstacles"], first["agents"]], dim=1)
masks = torch.cat([first["obstacles_mask"], first["agents_mask"]], dim=1)
policy.fit_normalization(first["own"], slots, masks)
optimizer = torch.optim.Adam(policy.parameters(), lr=d.lr, weight_decay=d.weight_decay)
rng = np.random.default_rng(settings.seed)
losses = fit(policy, optimizer, data, epochs, d.batch_size, d.alpha, rng, None, d.mirror_prob, d.lr_at,
             d.pos_weight)  # fmt: skip
checkpoint.save(out, policy, round=rounds - 1)
print(f"{run}: rounds 0..{rounds - 1}, {len(data['own'])} samples, {epochs} epochs -> {out}; {losses}")
