"""Pictures: top-down maps, camera strips, and (later) grasp renders and animations."""
