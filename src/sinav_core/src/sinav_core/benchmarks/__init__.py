"""Benchmarks behind ``sinav bench``: each returns one JSON-ready dict of figures."""
