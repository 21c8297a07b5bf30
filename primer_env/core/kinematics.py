"""The continuous part of a simulation step, for every drone and substep, in one compiled call.

From the committed plans' samples (:func:`~primer_env.core.plan_store.sample_rows`) it computes
what the drones fly and see at each substep: the localization error's reflected random walk, true
positions, the obstacles' positions, the
attitude (:func:`~primer_env.core.camera.attitude_from_flat`), the camera's view of each obstacle
(:meth:`~primer_env.core.camera.Camera.view`) and the FOV integrand, the box overlaps
(:func:`~primer_env.core.collision.box_overlaps`) and the dynamic-limit violations
(:class:`~primer_env.core.metrics.DynamicLimits`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from primer_env.core.camera import _attitudes, _view
from primer_env.core.collision import box_overlaps

#: Columns of :func:`substeps`' per-drone summary: substeps over a limit, substeps with an
#: obstacle in view, obstacles in view at the last substep, any translational / yaw violation.
SUMMARY = ("violating", "viewing", "in_view_last", "transl_any", "yaw_any")
VIOLATING, VIEWING, IN_VIEW_LAST, TRANSL_ANY, YAW_ANY = range(len(SUMMARY))


@njit(cache=True)
def substeps(
    raw, ts, walk, steps, bound, center, gain, offset, slower, tan_x, tan_y, depth, cos_half,
    limits, reach, err, true_pos, obs_pos, rot, in_view, in_range, cos_axis, fov, with_obstacles, hit,
    transl, yaw_violation, range_any, view_any, summary,
) -> tuple[int, int]:  # fmt: skip
    """Fill the per-substep outputs (shapes ``(k, n, ...)``; ``rot`` ``(k * n, 3, 3)`` and the
    camera's ``(k * n, m)``); returns the drone pairs in overlap. ``raw`` ``(4, n, >= k, 4)``:
    the committed plans' samples at ``ts``; ``walk`` ``(n, 3)``: the free walk, carried on, and
    ``steps`` ``(k, n, 3)`` its increments; ``limits``: v, a, j and yaw-rate limits with their
    tolerance. Per drone and substep, ``range_any`` / ``view_any``: some obstacle in range / in
    view; per drone, ``summary`` columns :data:`SUMMARY`. Returns the drone pairs in overlap
    and the drone-obstacle overlaps (counted per substep)."""
    k, n, m = len(ts), raw.shape[1], len(center)
    if bound > 0.0:
        for s in range(k):
            for i in range(n):
                for a in range(3):
                    walk[i, a] += steps[s, i, a]
                    # The free walk folded into [-bound, bound]: a walk reflected at both bounds.
                    y = np.mod(walk[i, a] + bound, 4.0 * bound)
                    err[s, i, a] = y - bound if y < 2.0 * bound else 3.0 * bound - y
    else:
        err[:] = 0.0
    acc = np.empty((k * n, 3))
    yaw = np.empty(k * n)
    for s in range(k):
        for i in range(n):
            for a in range(3):
                true_pos[s, i, a] = raw[0, i, s, a] - err[s, i, a]
                acc[s * n + i, a] = raw[2, i, s, a]
            yaw[s * n + i] = raw[0, i, s, 3]
        for o in range(m):
            tau = ts[s] / slower[o]
            p1, p2, p3 = tau * 1.0 + offset[o], tau * 2.0 + offset[o], tau * 3.0 + offset[o]
            obs_pos[s, o, 0] = gain[o, 0] * (np.sin(p1) + 2.0 * np.sin(p2)) + center[o, 0]
            obs_pos[s, o, 1] = gain[o, 1] * (np.cos(p1) - 2.0 * np.cos(p2)) + center[o, 1]
            obs_pos[s, o, 2] = gain[o, 2] * (-np.sin(p3)) + center[o, 2]
    _attitudes(acc, yaw, rot)
    if m:
        points = np.empty((k * n, m, 3))
        for s in range(k):
            for i in range(n):
                points[s * n + i] = obs_pos[s]
        _view(rot, true_pos.reshape(k * n, 3), points, tan_x, tan_y, depth, in_view, in_range, cos_axis)
    summary[:] = 0.0
    for s in range(k):
        for i in range(n):
            total = 0.0
            ranged = seen = False
            for o in range(m):
                f = cos_half - cos_axis[s * n + i, o]
                total += f**3
                ranged = ranged or in_range[s * n + i, o]
                seen = seen or in_view[s * n + i, o]
            fov[s, i] = total
            range_any[s, i], view_any[s, i] = ranged, seen
            over = False
            for order in range(3):  # v, a, j
                for a in range(3):
                    if abs(raw[order + 1, i, s, a]) > limits[order]:
                        over = True
            transl[s, i] = over
            yaw_violation[s, i] = abs(raw[1, i, s, 3]) > limits[3]
            summary[i, VIOLATING] += over or yaw_violation[s, i]
            summary[i, VIEWING] += seen
            summary[i, TRANSL_ANY] = max(summary[i, TRANSL_ANY], over)
            summary[i, YAW_ANY] = max(summary[i, YAW_ANY], yaw_violation[s, i])
    for i in range(n):
        for o in range(m):
            summary[i, IN_VIEW_LAST] += in_view[(k - 1) * n + i, o]
    pairs = box_overlaps(true_pos, obs_pos, reach, with_obstacles, hit)
    return pairs, int(with_obstacles.sum())
