"""Offline learning: multi-agent fuzzy Q-learning with PNN action prediction (docs/training.md).

Four groups (docs/architecture.md "host_trainer"): `method` (the paper, one module per
part), `training` (running it), `evaluation` (judging a team) and `tools` (what is built
from a run: its export, its report, the ablations, the shipped default team). Imports go
method <- evaluation <- training <- tools, never back; `cli` registers the verbs.
"""
