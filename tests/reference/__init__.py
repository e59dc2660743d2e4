"""Golden data (with the scripts that regenerate them) for solver regression tests."""
