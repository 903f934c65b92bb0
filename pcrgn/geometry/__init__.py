"""Pure-numpy geometry: transforms, cameras, point clouds, grasps. Never imports the simulator."""
