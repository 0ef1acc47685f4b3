"""Benchmarks (run as scripts) and the peers they compare against."""
