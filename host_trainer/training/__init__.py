"""Running the method: a training run from a config to a run directory.

rollout (one trial of B matches: the method over the simulator and the C engine's batch
entry points), action_stats (the probes' returns per rule and action), train (the
single-process loop: trials, sharing, relabelling, curriculum, metrics, checkpoints, the
paper's evaluation games), parallel and ray_backend (rollout workers on local processes
or a Ray cluster), run (`run_training`: picks the trainer and drives it), checkpoint (the
crash-safe run state), tables (a learning state as engine tables: self-play and the
evaluation games need them during training) and bench (`mirosot bench train`). Imports
host_trainer.method and host_trainer.evaluation, never host_trainer.tools.
"""
