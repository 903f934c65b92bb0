"""Procedural graspable objects built as unions of convex parts (see ``objects``)."""
