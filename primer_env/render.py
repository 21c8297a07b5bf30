"""Rendering of the swarm with matplotlib (imported lazily, only when rendering is asked for).

Two panels: a top view (x-y) and a side view (x-z). Drawn: drones (their boxes, true positions),
committed plans for the next seconds (solid), candidates in the delay check (dashed), FOV
frustums (the wedge of the camera's horizontal field of view out to its depth), obstacles (boxes,
their knots faintly), each obstacle's prediction as known to drone 0 (dotted) and the goals (x).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from primer_env.observation import FIT_TIMES

if TYPE_CHECKING:
    from primer_env.config import EnvConfig
    from primer_env.simulation import Swarm

_PLAN_TIMES = np.linspace(0.0, 4.0, 40)


class Renderer:
    """Draws a :class:`~primer_env.simulation.Swarm`; ``draw`` returns an HxWx3 uint8 image."""

    def __init__(self, mode: str, config: EnvConfig, size_px: tuple[int, int] = (960, 540)) -> None:
        try:
            import matplotlib
        except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
            raise ImportError("rendering needs matplotlib: pip install matplotlib") from exc
        if mode == "rgb_array":
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self.plt = plt
        self.mode = mode
        self.cfg = config
        dpi = 96
        self.fig = plt.figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
        self.top = self.fig.add_axes((0.05, 0.08, 0.55, 0.85))
        self.side = self.fig.add_axes((0.67, 0.08, 0.30, 0.85))
        if mode == "human":
            plt.ion()
            self.fig.show()

    def draw(self, swarm: Swarm) -> np.ndarray | None:
        top, side = self.top, self.side
        top.cla()
        side.cla()
        colors = self.plt.rcParams["axes.prop_cycle"].by_key()["color"]
        t = swarm.t
        obs_now = swarm.obstacles.position([t])[0]
        knot_t = t + np.linspace(0.0, 2 * np.pi * float(swarm.obstacles.slower.max(initial=1.0)), 200)
        knots = swarm.obstacles.position(knot_t)
        for o in range(swarm.obstacles.num):
            top.plot(knots[:, o, 0], knots[:, o, 1], color="0.85", lw=0.8, zorder=1)
            side.plot(knots[:, o, 0], knots[:, o, 2], color="0.85", lw=0.8, zorder=1)
            self._box(top, obs_now[o, [0, 1]], swarm.obstacles.size[o, [0, 1]], "0.35")
            self._box(side, obs_now[o, [0, 2]], swarm.obstacles.size[o, [0, 2]], "0.35")
        if swarm.n and swarm.obstacles.num:
            _, pred = swarm.perception.predict(0, t, t + FIT_TIMES, swarm.loc_error[0])
            for path in pred:
                top.plot(path[:, 0], path[:, 1], ":", color="0.3", lw=1.0)
                side.plot(path[:, 0], path[:, 2], ":", color="0.3", lw=1.0)
        for i in range(swarm.n):
            c = colors[i % len(colors)]
            plan = swarm.decon.committed(i).sample(t + _PLAN_TIMES).p
            top.plot(plan[:, 0], plan[:, 1], "-", color=c, lw=1.5)
            side.plot(plan[:, 0], plan[:, 2], "-", color=c, lw=1.5)
            cand = swarm.decon.candidate(i)
            if cand is not None:
                path = cand.sample(t + _PLAN_TIMES).p
                top.plot(path[:, 0], path[:, 1], "--", color=c, lw=1.0)
            p = swarm.true_pos[i]
            size = np.full(2, self.cfg.drone_size)
            self._box(top, p[[0, 1]], size, c)
            self._box(side, p[[0, 2]], size, c)
            self._frustum(top, p, swarm.rot[i], c)
            g = swarm.goals[i]
            top.plot(g[0], g[1], "x", color=c, ms=8, mew=2)
            side.plot(g[0], g[2], "x", color=c, ms=8, mew=2)
        span = (
            np.vstack([swarm.scenario.starts, swarm.goals, obs_now])
            if swarm.obstacles.num
            else np.vstack([swarm.scenario.starts, swarm.goals])
        )
        lo, hi = span.min(axis=0) - 2.0, span.max(axis=0) + 2.0
        top.set_xlim(lo[0], hi[0])
        top.set_ylim(lo[1], hi[1])
        top.set_aspect("equal", adjustable="box")
        top.set_title(f"top view   t = {t:5.2f} s")
        top.set_xlabel("x [m]")
        top.set_ylabel("y [m]")
        side.set_xlim(lo[0], hi[0])
        side.set_ylim(min(lo[2], -0.5), max(hi[2], 3.0))
        side.set_aspect("equal", adjustable="box")
        side.set_title("side view")
        side.set_xlabel("x [m]")
        side.set_ylabel("z [m]")
        self.fig.canvas.draw()
        if self.mode == "human":
            self.fig.canvas.flush_events()
            self.plt.pause(1.0 / max(1.0, 1.0 / self.cfg.decision_dt))
            return None
        image = np.asarray(self.fig.canvas.buffer_rgba())[..., :3]
        return np.ascontiguousarray(image, dtype=np.uint8)

    def _box(self, ax, center: np.ndarray, size: np.ndarray, color: str) -> None:
        from matplotlib.patches import Rectangle

        ax.add_patch(
            Rectangle(
                center - size / 2,
                size[0],
                size[1],
                facecolor=color,
                edgecolor="k",
                lw=0.5,
                alpha=0.8,
                zorder=3,
            )
        )

    def _frustum(self, ax, p: np.ndarray, rot: np.ndarray, color: str) -> None:
        axis = rot[:, 0]
        heading = np.arctan2(axis[1], axis[0])
        half = np.deg2rad(self.cfg.fov_x_deg) / 2.0
        depth = self.cfg.fov_depth
        angles = heading + np.linspace(-half, half, 12)
        xs = np.concatenate([[p[0]], p[0] + depth * np.cos(angles), [p[0]]])
        ys = np.concatenate([[p[1]], p[1] + depth * np.sin(angles), [p[1]]])
        ax.fill(xs, ys, color=color, alpha=0.08, zorder=0)
        ax.plot(xs, ys, color=color, alpha=0.4, lw=0.6, zorder=0)

    def close(self) -> None:
        self.plt.close(self.fig)
