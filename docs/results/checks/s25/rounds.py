"""Plot a DAgger run's per-round validation (success, travel time, FOV rate) from its state.json.

python docs/results/checks/s25/rounds.py RUN_DIR OUT.png
"""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

history = json.loads((Path(sys.argv[1]) / "state.json").read_text())["history"]
rounds = [h["round"] for h in history]
panels = [
    ("eval_success", "validation success [%]", 100.0),
    ("eval_travel_time", "validation travel [s]", 1.0),
    ("eval_fov_rate", "validation FOV rate [%]", 100.0),
    ("loss", "training loss (last epoch)", 1.0),
]
fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.2))
for ax, (key, label, scale) in zip(axes, panels, strict=True):
    ax.plot(rounds, [scale * h[key] for h in history], "o-", ms=3)
    ax.axvline(11.5, color="grey", lw=0.8, ls="--")  # the 12 rounds of the default config end here
    ax.set_xlabel("DAgger round")
    ax.set_title(label, fontsize=10)
    ax.grid(alpha=0.3)
fig.suptitle(f"{Path(sys.argv[1]).name}: 50 validation episodes per round (single trefoil)", fontsize=10)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
