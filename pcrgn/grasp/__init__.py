"""Grasp detection: antipodal sampling on a cloud with normals (the learned detector comes later)."""
