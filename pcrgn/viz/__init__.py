"""Pictures: top-down maps, camera strips, grasp pictures, labels that do not overlap, and the
report's self-contained replay page."""
