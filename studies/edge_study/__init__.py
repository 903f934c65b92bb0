"""The centroid error that mask edge bleed causes, with and without clustering."""
