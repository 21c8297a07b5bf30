"""A recording of what the env computes, so that a faster step can be shown to compute the same.

    python tests/primer_env/env_recording.py        # rewrite tests/primer_env/data/env_recording.npz

For 1, 3, 8 and 32 drones (position exchange, 2 obstacles, deconfliction on, the bench's small
random actions) it steps the env :data:`STEPS` times and keeps, per step, every reward,
termination, truncation and info value in full, and the observations in full up to
:data:`FULL_UP_TO` drones; above, as fingerprints (their size, their sum and
:data:`PROJECTIONS` projections on fixed random vectors, which a change of an entry beyond
round-off moves), so that the file stays small. The episode metrics are kept in full at the end. Rewrite the
recording only for a change that is meant to alter what the env computes, and say so in its
commit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import primer_env
from primer_env.env import INFO_KEYS

SIZES = (1, 3, 8, 32)
STEPS = 200
PROJECTIONS = 16
FULL_UP_TO = 3
PATH = Path(__file__).resolve().parent / "data" / "env_recording.npz"
OBS_KEYS = ("own", "obstacles", "obstacles_mask", "agents", "agents_mask")


def _weights(length: int) -> np.ndarray:
    """Fixed projection vectors for an observation vector of ``length`` entries."""
    return np.random.default_rng(length).uniform(-1.0, 1.0, (PROJECTIONS, length))


def _obs_vector(obs: dict, agents: list[str]) -> np.ndarray:
    return np.concatenate([np.ravel(obs[a][k]).astype(float) for a in agents for k in OBS_KEYS])


def record(num_drones: int, steps: int = STEPS) -> dict[str, np.ndarray]:
    """What the env computes over ``steps`` steps with ``num_drones`` drones (arrays by name)."""
    env = primer_env.parallel_env(
        scenario="position_exchange", num_drones=num_drones, num_obstacles=2, deconfliction=True
    )
    rng = np.random.default_rng(num_drones)
    agents = list(env.possible_agents)
    obs, infos = env.reset(seed=num_drones)
    out: dict[str, list] = {"obs": [], "rewards": [], "done": [], "infos": []}

    def keep(obs: dict, infos: dict, rewards: dict, terms: dict, truncs: dict) -> None:
        vec = _obs_vector(obs, agents)
        full = num_drones <= FULL_UP_TO
        out["obs"].append(vec if full else np.concatenate([[vec.size, vec.sum()], _weights(vec.size) @ vec]))
        out["rewards"].append([rewards.get(a, np.nan) for a in agents])
        out["done"].append([float(terms.get(a, False)) + 2.0 * float(truncs.get(a, False)) for a in agents])
        out["infos"].append([[float(infos[a][k]) for k in INFO_KEYS] for a in agents])

    keep(obs, infos, {}, {}, {})
    for step in range(steps):
        if not env.agents:
            obs, infos = env.reset(seed=num_drones + 1000 + step)
        actions = {a: rng.uniform(-0.1, 0.1, 22) for a in env.agents}
        obs, rewards, terms, truncs, infos = env.step(actions)
        keep(obs, infos, rewards, terms, truncs)
    metrics = env.metrics()
    return {
        **{k: np.array(v, dtype=float) for k, v in out.items()},
        "metric_names": np.array(sorted(metrics)),
        "metrics": np.array([metrics[k] for k in sorted(metrics)], dtype=float),
    }


def write(path: Path = PATH) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"{n}/{k}": v for n in SIZES for k, v in record(n).items()}
    np.savez_compressed(path, **arrays)


if __name__ == "__main__":
    write()
    print(f"wrote {PATH} ({PATH.stat().st_size / 1e3:.0f} kB)")
