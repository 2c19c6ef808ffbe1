"""The same parallel training on a Ray cluster: the workers are Ray actors.

`RayPool` runs `host_trainer.training.parallel.WorkerCore` in one actor per worker (1 CPU each)
and is driven by the same coordinator (`ParallelTrainer`) as the local worker
processes: the same seeds, the same worker order, the same merge at policy sharing, so
a Ray run gives bit-identical tables to a local run with the same worker count.

Ray is the optional `cluster` extra (`pip install 'mirosot-masrl[cluster]'`); it is
imported only here, when a Ray run starts. Every node of the cluster needs this project
installed (the actors import host_trainer, sim and engine_c there).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from host_trainer.method.config import TrainConfig
from host_trainer.training.parallel import PNNState, WorkerCore, resolve_workers

MISSING = ("Ray is not installed: --ray needs the optional 'cluster' extra "
           "(pip install 'mirosot-masrl[cluster]', i.e. ray>=2.9)")


def import_ray() -> Any:
    """The ray module, or a RuntimeError that says how to install it."""
    try:
        import ray
    except ImportError:
        raise RuntimeError(MISSING) from None
    return ray


def connect(address: str) -> Any:
    """Join the cluster at `address` (as ray.init takes it: 'auto', 'ray://host:10001',
    'local' for a new local instance) unless this process is already connected."""
    ray = import_ray()
    if not ray.is_initialized():
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as err:
            raise RuntimeError(f"cannot connect to the Ray cluster at {address!r}: {err}") \
                from None
    return ray


class RayPool:
    """W WorkerCore actors on a Ray cluster; `workers = 0` uses every CPU of the cluster."""

    def __init__(self, cfg: TrainConfig, address: str) -> None:
        self._owns_connection = not import_ray().is_initialized()
        ray = connect(address)
        self._ray = ray
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = resolve_workers(cfg.workers, cfg.matches, available=cpus)
        actor = ray.remote(num_cpus=1)(WorkerCore)
        self._actors = [actor.remote(cfg.to_dict(), w, self.workers)
                        for w in range(self.workers)]

    def _get(self, refs: list[Any]) -> list[Any]:
        try:
            return list(self._ray.get(refs))
        except self._ray.exceptions.RayError as err:
            raise RuntimeError(f"a Ray rollout worker failed: {err}") from None

    def run_trial(self, trial: int, tier: str, lr: float, temperature: float,
                  opponent_tables: bytes | None = None) -> list[dict[str, Any]]:
        return self._get([a.run.remote(trial, tier, lr, temperature, opponent_tables)
                          for a in self._actors])

    def states(self) -> Iterator[tuple[np.ndarray, PNNState]]:
        refs = [a.state.remote() for a in self._actors]
        for ref in refs:  # worker order; one worker's q in memory at a time
            q, pnn = self._get([ref])[0]
            yield q, pnn

    def load(self, q: np.ndarray, pnn: PNNState) -> None:
        q_ref = self._ray.put(np.ascontiguousarray(q, dtype=np.float64))
        self._get([a.load.remote(q_ref, pnn) for a in self._actors])

    def rng_states(self) -> list[dict[str, Any]]:
        return self._get([a.get_rng.remote() for a in self._actors])

    def set_rng_states(self, states: list[dict[str, Any]]) -> None:
        if len(states) != self.workers:
            raise ValueError(f"{len(states)} generator states for {self.workers} workers")
        self._get([a.set_rng.remote(s) for a, s in zip(self._actors, states, strict=True)])

    def close(self) -> None:
        for a in self._actors:
            self._ray.kill(a)
        self._actors = []
        if self._owns_connection:  # joined for this run: leave the cluster again
            self._ray.shutdown()
            self._owns_connection = False
