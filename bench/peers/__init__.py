"""Peer methods the benchmarks compare our models against (not part of the product)."""
