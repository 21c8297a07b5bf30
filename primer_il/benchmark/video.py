"""A GIF of one episode flown by a planner (the env's ``rgb_array`` render, written with imageio)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import primer_env
from primer_il.evaluation import Planner


def record(planner: Planner, env_kwargs: dict[str, Any], seed: int, path: Path, every: int = 2,
           fps: float = 10.0, max_frames: int = 150) -> int:  # fmt: skip
    """Fly one episode and write every ``every``-th step (half-size frames) to ``path``.

    Returns the number of frames. Needs the ``imageio`` package (the ``video`` extra).
    """
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise ImportError("the benchmark video needs imageio: pip install 'primer[video]'") from exc
    env = primer_env.parallel_env(render_mode="rgb_array", **env_kwargs)
    frames = []
    try:
        obs, infos = env.reset(seed=seed)
        if hasattr(planner, "warm_up"):
            planner.warm_up(obs)
        step = 0
        while env.agents and len(frames) < max_frames:
            if step % every == 0:
                frames.append(np.ascontiguousarray(env.render()[::2, ::2]))
            obs, _, _, _, infos = env.step(planner.actions(env, obs, infos))
            step += 1
        frames.append(np.ascontiguousarray(env.render()[::2, ::2]))
    finally:
        env.close()
    imageio.mimsave(path, frames, duration=1.0 / fps, loop=0)
    return len(frames)
