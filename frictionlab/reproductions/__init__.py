"""Reproductions of the lab papers: each module has ``run(*, quick=False, artifacts=None) -> dict``."""
