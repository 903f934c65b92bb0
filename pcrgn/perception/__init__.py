"""Perception (paper, Section 4.1): instance masks from a `Segmenter` chosen by name (the
simulator's ground truth, or the learned segmenter of `learned/`), the objects' point clouds,
their clustering, and the object map that fuses them over views."""
