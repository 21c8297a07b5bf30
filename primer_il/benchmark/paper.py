"""The paper's tables (docs/benchmark.md), as data to print beside ours.

The paper's machine was an i9-9900K with 16 threads; ours has 2 cores. Compute times are
therefore compared as ratios measured in one run (the ``speed`` suite), not across tables.
"""

from __future__ import annotations

#: "PRIMER vs PARM*": one drone, one trefoil obstacle, flying diagonally past it.
PAPER_SINGLE: list[dict[str, object]] = [
    {"planner": "PARM*", "cost": 403.0, "compute_ms": 4495.8, "success": 100.0, "obst_failure": 0.0,
     "dyn_failure": 0.0},
    {"planner": "PRIMER", "cost": 431.0, "compute_ms": 0.8008, "success": 100.0, "obst_failure": 0.0,
     "dyn_failure": 0.0},
]  # fmt: skip

#: "Simulation benchmarking": position exchange on a 3 m circle, 0.5 m boxes, v/a/j 2/10/30.
PAPER_MULTI: list[dict[str, object]] = [
    {"env": "1 agent + 2 obst", "planner": "PARM", "trajs": 1, "compute_ms": 746, "success": 100,
     "travel_time": 8.5, "fov_rate": 22.1, "max_cont_fov_frames": 18.5, "transl_viol": 9.4, "yaw_viol": 0},
    {"env": "1 agent + 2 obst", "planner": "PARM", "trajs": 6, "compute_ms": 1388, "success": 100,
     "travel_time": 7.3, "fov_rate": 25.5, "max_cont_fov_frames": 15.1, "transl_viol": 10.9, "yaw_viol": 0},
    {"env": "1 agent + 2 obst", "planner": "PARM*", "trajs": 1, "compute_ms": 1462, "success": 100,
     "travel_time": 7.0, "fov_rate": 26.4, "max_cont_fov_frames": 31.1, "transl_viol": 0, "yaw_viol": 0},
    {"env": "1 agent + 2 obst", "planner": "PARM*", "trajs": 6, "compute_ms": 3636, "success": 100,
     "travel_time": 9.1, "fov_rate": 20.6, "max_cont_fov_frames": 26.0, "transl_viol": 0, "yaw_viol": 0},
    {"env": "1 agent + 2 obst", "planner": "PRIMER", "trajs": 6, "compute_ms": 140, "success": 100,
     "travel_time": 4.2, "fov_rate": 22.0, "max_cont_fov_frames": 33.0, "transl_viol": 0, "yaw_viol": 0},
    {"env": "3 agents + 2 obst", "planner": "PARM", "trajs": 1, "compute_ms": 728, "success": 100,
     "travel_time": 25.7, "fov_rate": 17.1, "max_cont_fov_frames": 36.0, "transl_viol": 3.2, "yaw_viol": 0},
    {"env": "3 agents + 2 obst", "planner": "PARM", "trajs": 6, "compute_ms": 1415, "success": 100,
     "travel_time": 9.3, "fov_rate": 21.0, "max_cont_fov_frames": 49.0, "transl_viol": 7.8, "yaw_viol": 0},
    {"env": "3 agents + 2 obst", "planner": "PARM*", "trajs": 1, "compute_ms": 1839, "success": 60,
     "travel_time": 8.5, "fov_rate": 24.0, "max_cont_fov_frames": 63.3, "transl_viol": 0, "yaw_viol": 0},
    {"env": "3 agents + 2 obst", "planner": "PARM*", "trajs": 6, "compute_ms": 5762, "success": 90,
     "travel_time": 14.1, "fov_rate": 24.3, "max_cont_fov_frames": 101.1, "transl_viol": 0, "yaw_viol": 0},
    {"env": "3 agents + 2 obst", "planner": "PRIMER", "trajs": 6, "compute_ms": 109, "success": 100,
     "travel_time": 6.6, "fov_rate": 22.6, "max_cont_fov_frames": 60.2, "transl_viol": 0.3, "yaw_viol": 0},
]  # fmt: skip

#: The paper's headline speed-up (PARM* 4495.8 ms against PRIMER 0.8008 ms, single obstacle).
PAPER_SPEEDUP = 4495.8 / 0.8008
