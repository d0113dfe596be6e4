"""Benchmarks behind ``cavis bench NAME``; :mod:`cavis.bench.machine` prints the context."""
