"""Benchmarks: each module prints figures (``--json`` for machine-readable output)."""
