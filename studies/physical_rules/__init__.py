"""Under the physical rules: which of PCRGN's own grasp candidates lift."""
