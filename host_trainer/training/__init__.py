"""Running the method: a training run from a config to a run directory, and its export.

rollout (one trial of B matches: the method over the simulator and the C engine's batch
entry points), action_stats (the probes' returns per rule and action), train (the trial
loop: sharing, relabelling, curriculum, metrics, checkpoints), parallel and ray_backend
(rollout workers on local processes or a Ray cluster), checkpoint (the crash-safe run
state), export (a run's state as engine tables; self-play needs it during training),
default_team (the shipped team from committed probe configs) and bench (`mirosot bench
train`). Imports host_trainer.method, never host_trainer.evaluation.
"""
