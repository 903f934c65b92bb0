"""Perception: instance masks (ground truth now, learned later) and the object point clouds."""
