"""Parallel rollout workers, synchronised at policy sharing (Eq 34).

With W > 1 workers each worker owns a copy of the four agents' q tables and of the PNN
and plays its own share of every trial's `matches` (worker w: `match_shares`), seeded
from the run seed, the trial and w. Between two synchronisations the workers learn
independently; at a synchronisation the coordinator (`ParallelTrainer`, in the main
process) gathers every worker's tables in worker order and merges them:

- q: the mean over the W workers, then, when policy sharing is due, Eq 34's mean over
  the four agents - together the mean of all 4W tables (`merge_q`);
- PNN: `merge_pnn` - as if the workers' new samples had been inserted into the shared
  PNN one worker after the other (FIFO per class, at most `pnn_max_per_class`), action
  counts of Eq 9 and accuracy counters summed, Eq 10's running class rewards averaged
  over the workers that saw the class;
- then the PNN relabelling, if one came due since the last synchronisation;

and sends the merged state back to every worker. Synchronisations happen after every
`sharing_period`-th trial (every `checkpoint_period`-th when sharing is off) and after
the last trial; checkpoints are written at synchronisations, so a checkpoint holds one
set of tables (the same format as a single-process run) plus every worker's
action-selection generator state, and a resumed run is bit-identical.

Workers are processes of the "spawn" context (`ProcessPool`) or Ray actors
(`host_trainer.training.ray_backend.RayPool`); both run `WorkerCore`. Over the process pipes go
plain dicts of numbers and small arrays, and the q tables as raw bytes.
"""

from __future__ import annotations

import multiprocessing
import os
import traceback
from collections.abc import Iterator
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from host_trainer.method.config import TrainConfig
from host_trainer.method.pnn import COUNT_MAX, N_ACTIONS
from host_trainer.method.sharing import share_q, sharing_due
from host_trainer.training.checkpoint import load_checkpoint, rng_from_state, rng_state
from host_trainer.training.rollout import Learner, TrialStats, run_trial
from host_trainer.training.train import (
    CHECKPOINT,
    Trainer,
    _sum_stats,
    trial_seeds,
)

PNNState = dict[str, np.ndarray]


# --- how a run is split ---------------------------------------------------------------


def resolve_workers(requested: int, matches: int, available: int | None = None) -> int:
    """Workers of a run: `requested`, or for 0 every available core (os.cpu_count() when
    `available` is None), never more than `matches` (each worker plays >= 1 match)."""
    if requested < 0:
        raise ValueError(f"workers must be >= 0, got {requested}")
    if requested == 0:
        requested = available if available is not None else (os.cpu_count() or 1)
    return max(1, min(int(requested), matches))


def match_shares(matches: int, workers: int) -> list[int]:
    """Matches of each worker: as even as possible, the first ones one more."""
    if not 1 <= workers <= matches:
        raise ValueError(f"need 1 <= workers <= matches, got {workers} workers, "
                         f"{matches} matches")
    base, extra = divmod(matches, workers)
    return [base + (1 if w < extra else 0) for w in range(workers)]


def worker_seeds(seed: int, trial: int, worker: int, workers: int) -> list[int]:
    """World, vision and opponent seeds of worker `worker`'s share of trial `trial`.
    One worker draws exactly the single-process seeds."""
    if workers == 1:
        return trial_seeds(seed, trial)
    ss = np.random.SeedSequence([seed, trial, 1 + worker])
    return [int(v) for v in ss.generate_state(3)]


def worker_rng(seed: int, worker: int, workers: int) -> np.random.Generator:
    """Action-selection generator of a worker (one worker: the single-process one)."""
    key = [seed, 1 << 20] if workers == 1 else [seed, 1 << 20, 1 + worker]
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(key)))


def sync_due(trials_done: int, cfg: TrainConfig) -> bool:
    """Workers synchronise at policy sharing; with sharing off, at the checkpoint period;
    and always after the last trial."""
    period = cfg.sharing_period if cfg.sharing_period > 0 else cfg.checkpoint_period
    return trials_done == cfg.trials or (trials_done > 0 and trials_done % period == 0)


# --- the merge at a synchronisation -------------------------------------------------


def merge_q(total: np.ndarray, workers: int, share: bool) -> np.ndarray:
    """`total` = the sum of the workers' q (4, ...) in worker order -> merged in place:
    the mean over workers, then Eq 34 (the mean over the four agents) if `share`."""
    total /= workers
    if share:
        share_q(total)  # Eq 34 over agents after the mean over workers: all 4W tables
    return total


def merge_pnn(base: PNNState, states: list[PNNState], max_per_class: int) -> PNNState:
    """Merge the workers' PNNs that all started from `base` (the last merged state).

    Samples: per class, the base samples then worker 0's new samples, worker 1's, ...,
    each in insertion order, of which the last `max_per_class` stay - exactly the FIFO
    result of inserting the workers' samples one worker after the other (every sample of
    that result is still held by its worker or by the base). Serial numbers are
    reassigned in that order and each class is stored oldest first (the slot order of a
    FIFO class is not recoverable once a worker replaced samples; the PNN's sums do not
    depend on it beyond float rounding). Class counts (Eq 9) and accuracy counters: the
    base plus every worker's increase. Class reward means (Eq 10): the mean over the
    workers that have seen the class. One worker: its state, its samples oldest first.
    """
    base_next = int(base["pnn_counters"][0])
    out: PNNState = {k: np.array(v, copy=True) for k, v in base.items()}
    offsets, off = [], 0
    for st in states:
        offsets.append(off)
        off += int(st["pnn_counters"][0]) - base_next
    dim = base["pnn_samples"].shape[-1]
    for k in range(N_ACTIONS):
        keys: list[int] = []
        xs: list[np.ndarray] = []
        agents: list[int] = []
        nb = int(base["pnn_n"][k])
        for j in range(nb):
            keys.append(int(base["pnn_serial"][k, j]))
            xs.append(base["pnn_samples"][k, j])
            agents.append(int(base["pnn_sample_agent"][k, j]))
        for st, o in zip(states, offsets, strict=True):
            for j in range(int(st["pnn_n"][k])):
                serial = int(st["pnn_serial"][k, j])
                if serial >= base_next:  # inserted by this worker since the last merge
                    keys.append(base_next + o + serial - base_next)
                    xs.append(st["pnn_samples"][k, j])
                    agents.append(int(st["pnn_sample_agent"][k, j]))
        order = sorted(range(len(keys)), key=lambda i: keys[i])[-max_per_class:]
        n = len(order)
        out["pnn_n"][k] = n
        out["pnn_samples"][k] = 0.0
        out["pnn_sample_agent"][k] = 0
        out["pnn_serial"][k] = 0
        if n:
            out["pnn_samples"][k, :n] = np.stack([xs[i] for i in order]).reshape(n, dim)
            out["pnn_sample_agent"][k, :n] = [agents[i] for i in order]
            out["pnn_serial"][k, :n] = [keys[i] for i in order]
    # a worker that halved its counts (Eq 9 range limit) contributes no increase
    counts = base["pnn_class_count"].astype(np.int64).copy()
    for st in states:
        counts += np.maximum(st["pnn_class_count"] - base["pnn_class_count"], 0)
    while counts.sum() > COUNT_MAX:
        counts //= 2
    out["pnn_class_count"] = counts
    seen = np.zeros(N_ACTIONS, dtype=bool)
    sums = np.zeros(N_ACTIONS)
    num = np.zeros(N_ACTIONS)
    for st in states:
        s = st["pnn_reward_seen"].astype(bool)
        seen |= s
        sums += np.where(s, st["pnn_reward_mean"], 0.0)
        num += s
    out["pnn_reward_mean"] = np.where(seen, sums / np.maximum(num, 1), base["pnn_reward_mean"])
    out["pnn_reward_seen"] = seen | base["pnn_reward_seen"].astype(bool)
    counters = base["pnn_counters"].astype(np.int64).copy()
    counters[0] = base_next + off
    for st in states:
        counters[1:] += st["pnn_counters"][1:] - base["pnn_counters"][1:]
    out["pnn_counters"] = counters
    return out


# --- one worker ---------------------------------------------------------------------


class WorkerCore:
    """One worker: its share of the matches, its copy of the q tables and the PNN, its
    action-selection generator. Runs inside a worker process or a Ray actor."""

    def __init__(self, cfg_dict: dict[str, Any], index: int, workers: int) -> None:
        import engine_c

        cfg = TrainConfig.from_dict(cfg_dict)
        self.index, self.workers, self.seed = index, workers, cfg.seed
        share = match_shares(cfg.matches, workers)[index]
        self.cfg = replace(cfg, matches=share, workers=1)
        self.learner = Learner(self.cfg)
        self.engine = engine_c.Engine()
        self.rng = worker_rng(cfg.seed, index, workers)

    def run(self, trial: int, tier: str, lr: float, temperature: float,
            opponent_tables: bytes | None = None) -> dict[str, Any]:
        """Play and learn this worker's share of trial `trial` (a 'self' opponent plays
        `opponent_tables`); its TrialStats as a dict."""
        seeds = worker_seeds(self.seed, trial, self.index, self.workers)
        stats = run_trial(self.learner, self.engine, tier, seeds, lr, temperature, self.rng,
                          opponent_tables)
        return asdict(stats)

    def q(self) -> np.ndarray:
        return self.learner.fq.q

    def pnn_state(self) -> PNNState:
        return {k: np.asarray(v) for k, v in self.learner.pnn.state_arrays().items()}

    def state(self) -> tuple[np.ndarray, PNNState]:
        return self.q(), self.pnn_state()

    def load(self, q: np.ndarray, pnn: PNNState) -> None:
        if q.shape != self.learner.fq.q.shape:
            raise ValueError(f"q of shape {q.shape}, this worker has {self.learner.fq.q.shape}")
        self.learner.fq.q[:] = q
        self.learner.pnn.load_arrays(pnn)

    def get_rng(self) -> dict[str, Any]:
        return rng_state(self.rng)

    def set_rng(self, state: dict[str, Any]) -> None:
        self.rng = rng_from_state(state)


class WorkerPool(Protocol):
    """What the coordinator needs of a set of W workers (processes or Ray actors)."""

    workers: int

    def run_trial(self, trial: int, tier: str, lr: float, temperature: float,
                  opponent_tables: bytes | None = None) -> list[dict[str, Any]]: ...

    def states(self) -> Iterator[tuple[np.ndarray, PNNState]]: ...

    def load(self, q: np.ndarray, pnn: PNNState) -> None: ...

    def rng_states(self) -> list[dict[str, Any]]: ...

    def set_rng_states(self, states: list[dict[str, Any]]) -> None: ...

    def close(self) -> None: ...


# --- worker processes ---------------------------------------------------------------


def _worker_main(conn: Any, cfg_dict: dict[str, Any], index: int, workers: int) -> None:
    """Loop of a worker process: (command, args) in, ("ok", result) or ("error", text)
    out; q tables travel as raw bytes after the message. Ends on "close" or a closed pipe
    (the coordinator died), so an orphaned worker never lingers."""
    try:
        core = WorkerCore(cfg_dict, index, workers)
        conn.send(("ok", None))
    except Exception:  # noqa: BLE001 - reported to the coordinator, which raises
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            cmd, args = conn.recv()
        except (EOFError, OSError):
            return
        try:
            if cmd == "close":
                conn.send(("ok", None))
                return
            if cmd == "run":
                conn.send(("ok", core.run(**args)))
            elif cmd == "state":
                conn.send(("ok", core.pnn_state()))
                conn.send_bytes(memoryview(core.q()).cast("B"))
            elif cmd == "load":
                q = np.empty_like(core.q())
                conn.recv_bytes_into(memoryview(q).cast("B"))
                core.load(q, args["pnn"])
                conn.send(("ok", None))
            elif cmd == "get_rng":
                conn.send(("ok", core.get_rng()))
            elif cmd == "set_rng":
                core.set_rng(args["state"])
                conn.send(("ok", None))
            else:
                conn.send(("error", f"unknown worker command {cmd!r}"))
        except Exception:  # noqa: BLE001 - reported to the coordinator, which raises
            try:
                conn.send(("error", traceback.format_exc()))
            except (BrokenPipeError, OSError):
                return


class ProcessPool:
    """W worker processes of the 'spawn' context on this machine (one pipe each)."""

    def __init__(self, cfg: TrainConfig, workers: int, context: str = "spawn") -> None:
        if context not in ("spawn", "forkserver"):
            raise ValueError(f"context must be 'spawn' or 'forkserver', got {context!r}")
        ctx = multiprocessing.get_context(context)
        self.workers = workers
        self._q_shape: tuple[int, ...] | None = None
        self._conns: list[Any] = []
        self._procs: list[Any] = []
        try:
            for w in range(workers):
                parent, child = ctx.Pipe(duplex=True)
                proc = ctx.Process(target=_worker_main, args=(child, cfg.to_dict(), w, workers),
                                   name=f"mirosot-worker-{w}", daemon=True)
                proc.start()
                child.close()  # so the coordinator sees EOF when the worker dies
                self._conns.append(parent)
                self._procs.append(proc)
            for w in range(workers):
                self._reply(w)
        except BaseException:
            self.close()
            raise

    def _reply(self, w: int) -> Any:
        try:
            status, value = self._conns[w].recv()
        except (EOFError, OSError):
            self._procs[w].join(timeout=5)
            raise RuntimeError(f"rollout worker {w} died (exit code {self._procs[w].exitcode}"
                               "); workers are spawned processes, so a script that starts "
                               "a parallel run needs the `if __name__ == '__main__':` "
                               "guard") from None
        if status != "ok":
            raise RuntimeError(f"rollout worker {w} failed:\n{value}")
        return value

    def _send(self, w: int, message: tuple[str, dict[str, Any]], raw: Any = None) -> None:
        try:
            self._conns[w].send(message)
            if raw is not None:
                self._conns[w].send_bytes(raw)
        except (BrokenPipeError, OSError):
            self._procs[w].join(timeout=5)
            raise RuntimeError(f"rollout worker {w} died (exit code "
                               f"{self._procs[w].exitcode})") from None

    def _all(self, cmd: str, args: list[dict[str, Any]]) -> list[Any]:
        if len(args) != self.workers:
            raise ValueError(f"{len(args)} requests for {self.workers} workers")
        for w, a in enumerate(args):
            self._send(w, (cmd, a))
        replies, first_error = [], None
        for w in range(self.workers):  # gathered in worker order; every reply read, so a
            try:                       # failed command leaves the pipes in step
                replies.append(self._reply(w))
            except RuntimeError as err:
                first_error = first_error or err
        if first_error is not None:
            raise first_error
        return replies

    def run_trial(self, trial: int, tier: str, lr: float, temperature: float,
                  opponent_tables: bytes | None = None) -> list[dict[str, Any]]:
        spec = {"trial": trial, "tier": tier, "lr": lr, "temperature": temperature,
                "opponent_tables": opponent_tables}
        return self._all("run", [spec] * self.workers)

    def states(self) -> Iterator[tuple[np.ndarray, PNNState]]:
        """Every worker's (q, PNN state) in worker order; q is a fresh array each time."""
        if self._q_shape is None:
            raise RuntimeError("q shape unknown: call load() first")
        for w in range(self.workers):
            self._send(w, ("state", {}))
        for w, conn in enumerate(self._conns):
            pnn = self._reply(w)
            q = np.empty(self._q_shape)
            conn.recv_bytes_into(memoryview(q).cast("B"))
            yield q, pnn

    def load(self, q: np.ndarray, pnn: PNNState) -> None:
        q = np.ascontiguousarray(q, dtype=np.float64)
        self._q_shape = q.shape
        for w in range(self.workers):
            self._send(w, ("load", {"pnn": pnn}), raw=memoryview(q).cast("B"))
        for w in range(self.workers):
            self._reply(w)

    def rng_states(self) -> list[dict[str, Any]]:
        return self._all("get_rng", [{}] * self.workers)

    def set_rng_states(self, states: list[dict[str, Any]]) -> None:
        self._all("set_rng", [{"state": s} for s in states])

    def close(self) -> None:
        for conn in self._conns:
            try:
                conn.send(("close", {}))
            except (BrokenPipeError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()
                proc.join(timeout=5)
        for conn in self._conns:
            conn.close()
        self._conns, self._procs = [], []


# --- the coordinator ----------------------------------------------------------------


class ParallelTrainer(Trainer):
    """A run with W workers: the curriculum, metrics and checkpoints of `Trainer`, the
    trials played by a WorkerPool, the master learner holding the merged tables."""

    def __init__(self, cfg: TrainConfig, out_dir: str | Path, pool: WorkerPool) -> None:
        if cfg.probe_rate > 0.0:
            pool.close()
            raise ValueError("probe_rate > 0 runs in one process only: the workers do not "
                             "exchange the probe statistics")
        super().__init__(cfg, out_dir)
        self.pool = pool
        self.workers = pool.workers
        self.relabel_pending = False
        self.checkpoint_pending = False
        self.last_sync = 0  # trial of the last synchronisation (checkpoints are taken at one)
        self.pool.load(self.learner.fq.q, self.learner.pnn.state_arrays())

    def close(self) -> None:
        self.pool.close()

    # --- state ----------------------------------------------------------------------

    def rng_meta(self) -> dict[str, Any]:
        rngs = self.pool.rng_states()
        return {"rng": rngs[0], "workers": self.workers, "worker_rngs": rngs}

    def load(self) -> None:
        _, meta = load_checkpoint(self.out / CHECKPOINT)
        saved = int(meta.get("workers", 1))
        if saved != self.workers:
            raise ValueError(f"checkpoint was written by {saved} worker(s), this run has "
                             f"{self.workers}: set workers = {saved} to resume it")
        super().load()
        self.last_sync = self.trial
        rngs = meta.get("worker_rngs") or [meta["rng"]]
        self.pool.load(self.learner.fq.q, self.learner.pnn.state_arrays())
        self.pool.set_rng_states(rngs)

    # --- loop -----------------------------------------------------------------------

    def synchronise(self, share: bool) -> None:
        """Gather, merge (q: mean over workers, Eq 34 if `share`; PNN: merge_pnn), relabel
        if one came due, and send the merged state to every worker."""
        total = np.zeros_like(self.learner.fq.q)
        pnn_states = []
        for q, pnn in self.pool.states():  # worker order: a fixed float summation order
            total += q
            pnn_states.append(pnn)
        self.learner.fq.q[:] = merge_q(total, self.workers, share)
        if self.cfg.warm_start_trials and self.last_sync < self.cfg.warm_start_trials <= self.trial:
            self.learner.release_warm_start()  # at the first sync at or after its trial
        self.last_sync = self.trial
        base = {k: np.asarray(v) for k, v in self.learner.pnn.state_arrays().items()}
        self.learner.pnn.load_arrays(merge_pnn(base, pnn_states, self.cfg.pnn_max_per_class))
        if self.relabel_pending:
            self.learner.pnn.relabel(self.learner.preferred)
            self.relabel_pending = False
        self.pool.load(self.learner.fq.q, self.learner.pnn.state_arrays())

    def step_trial(self) -> TrialStats:
        cfg = self.cfg
        t, tier, lr, temp = self.trial_plan()
        total: dict[str, Any] = {}
        for part in self.pool.run_trial(t, tier, lr, temp, self.opponent_tables(tier)):
            _sum_stats(total, TrialStats(**part))
        stats = TrialStats(**total)
        self.trial += 1
        self.curriculum.trial_done()
        _sum_stats(self.period, stats)
        self.period_trials += 1
        if cfg.pnn_relabel_period and self.trial % cfg.pnn_relabel_period == 0:
            self.relabel_pending = True
        if self.trial % cfg.checkpoint_period == 0:
            self.checkpoint_pending = True
        synced = sync_due(self.trial, cfg)
        if synced:
            self.synchronise(share=sharing_due(self.trial, cfg.sharing_period))
        if self.trial % cfg.eval_period == 0 or self.trial == cfg.trials:
            self.close_period(tier, lr, temp)  # evaluation games on the merged tables
        if synced and (self.checkpoint_pending or self.trial == cfg.trials):
            self.save()
            self.checkpoint_pending = False
        return stats
