"""Benchmarks that print their numbers and record them in docs/ (no timed unit tests)."""
