"""Socket-driven episodes against in-process ones."""
