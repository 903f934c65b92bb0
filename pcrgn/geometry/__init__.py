"""NumPy and SciPy geometry: transforms, cameras, frames, point clouds, grasps, the gripper's
outline and the benchmark's grasp metric. Never imports the simulator."""
