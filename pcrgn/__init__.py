"""PCRGN: point-cloud-centric robotic grasping and navigation, with its MuJoCo household benchmark."""

__version__ = "0.1.0"
