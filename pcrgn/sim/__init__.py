"""The household simulator: assets, houses, the robot, rendering, cost map and planner.

Only this package imports MuJoCo. Rendering is headless: MUJOCO_GL defaults to EGL here,
before any submodule imports MuJoCo (set MUJOCO_GL=osmesa to use OSMesa instead).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
