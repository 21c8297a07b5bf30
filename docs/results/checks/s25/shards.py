"""What each DAgger round's shard holds: the states the rollouts visited and the expert's labels.

    python docs/results/checks/s25/shards.py RUN_DIR

Per round: samples; the drone's speed at the decision state (mean, and the share below 0.2 m/s);
the distance to the nearest known obstacle's predicted centre now (median, and the share within
1.5 m); the labelled total time T (mean over labelled samples) and the label's mean speed (the
straight distance from start to end over T); the share of samples without a label.
"""

import sys
from pathlib import Path

import numpy as np

from primer_env.core.trajectory import POS_SCALE, VEL_SCALE, duration_from_action

run = Path(sys.argv[1])
print("round samples speed_mean at_rest obst_dist_med near_1.5m label_T label_speed unlabelled")
for path in sorted((run / "shards").glob("round_*.npz")):
    d = np.load(path)
    speed = np.linalg.norm(d["own"][:, 0:3], axis=1) * VEL_SCALE
    has_obst = d["obstacles_mask"][:, 0] > 0
    dist = np.linalg.norm(d["obstacles"][has_obst, 0, 0:3], axis=1) * POS_SCALE
    labelled = d["expert_mask"][:, 0] > 0
    labels = d["expert_actions"][labelled, 0]
    T = duration_from_action(labels[:, 21])
    # The plan starts at the origin of frame f and rests at its last free point q7 (action 12:15).
    reach = np.linalg.norm(labels[:, 12:15], axis=1) * POS_SCALE / T
    print(
        f"{path.stem[-3:]:>5} {len(speed):7d} {speed.mean():10.2f} {np.mean(speed < 0.2):7.2f} "
        f"{np.median(dist):13.2f} {np.mean(dist < 1.5):9.2f} {np.mean(T):7.2f} {np.mean(reach):11.2f} "
        f"{1 - labelled.mean():10.2f}"
    )
