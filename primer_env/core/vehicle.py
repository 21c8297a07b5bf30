"""The drone's physical settings, each defined once: its camera, its dynamic limits, its size.

The environment flies with them (:class:`primer_env.config.EnvConfig`'s fields default to these)
and every planner plans with them (:class:`experts.config.ExpertConfig`'s too). A planner that
flies an environment takes that environment's values (``ExpertConfig.for_env``); a planner set
otherwise on purpose is an explicit override, logged, and one that differs without being asked
to is refused (docs/design.md#one-source-for-the-drones-settings).
"""

from __future__ import annotations

from primer_env.core.camera import Camera
from primer_env.core.metrics import DynamicLimits

#: The camera: 76 deg by 47 deg, 6 m deep (the paper's).
CAMERA = Camera()
#: The dynamic limits of the paper's benchmark: v 2 m/s, a 10 m/s^2, j 30 m/s^3, yaw rate 6.28 rad/s.
LIMITS = DynamicLimits()
#: Full edge (m) of the drone's box.
DRONE_SIZE = 0.2
