"""Offline learning: multi-agent fuzzy Q-learning with PNN action prediction (docs/training.md)."""
