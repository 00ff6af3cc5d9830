"""``studio stress``: perturbation sweeps of every method (docs/stress.md)."""
