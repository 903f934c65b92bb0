"""Object-level grasp labels (paper eq. 1-3) over GraspNet's grid, scored by the benchmark's own metric.

- `grid.py`: the grid (label points, 300 Fibonacci views, 12 angles, 4 depths, widths) and its settings.
- `cull.py`: collision culling first, conservative, so only grasps that may score are scored.
- `score.py`: every grid grasp's eq. (1) score from the benchmark's functions; eq. (2), eq. (3), GSNet's graspness.
- `sharing.py`: prototypes per category and the scale map that lends their labels to every instance.
- `cache.py`: one file per model, keyed by the model, the metric's source, the labeller's source and settings.
- `driver.py`: `pcrgn grasp labels`, on Ray (its measured rate: the study in `studies/grasp_label_rate/`).
"""
