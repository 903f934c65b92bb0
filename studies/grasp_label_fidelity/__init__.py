"""Grasp labels against the benchmark's scores and the oracle's grasps."""
