"""Benchmarks of cranectl (``python -m benchmarks``); see benchmarks/README.md."""
