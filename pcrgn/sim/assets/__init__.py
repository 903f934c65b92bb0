"""Procedural assets: the graspable objects (`objects`), unions of convex parts, the furniture
(`furniture`), and the shapes both are built from (`shapes`)."""
