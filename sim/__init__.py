"""Batched kinematic simulator of FIRA MiroSot 5 vs 5."""
