"""`mirosot bench train`: training throughput with 1 and 2 rollout workers, side by side,
with m = 3 teammates in the joint action (the paper's) and with m = 1.

One decision step = one agent's decision at a decision tick (TrialStats.decisions, the
same count as the metrics' `decisions`). For each m, both worker counts train the same
config from the same seed at a batch where numpy pays (BENCH_CONFIG: 256 matches per
trial, split over the workers); after one untimed warm-up trial each (process start,
first imports), they play alternating blocks of `sharing_period` trials - so every
block includes one worker synchronisation with its merge - and each block gives one
rate (decision steps or match frames / wall seconds). The result is the median over
the blocks. Alternating the two runs spreads any outside load on a shared machine
over both.

On a machine shared with other work the wall-clock rate measures the share of the cores
this run got, not what the workers can do. So each block also records CPU seconds on the
critical path - the coordinator's CPU time plus the largest worker's (Linux
/proc/PID/stat) - and `cpu_decision_steps_per_s` = decision steps / those seconds: the
rate the run reaches when every worker has a core of its own.

The top-level keys (decision_steps_per_s, match_frames_per_s, speedup_2_vs_1, cpu_*,
block_rates) are the m = 3 runs', as before; `match_frames_per_s_by_teammates` holds the
best worker count's median per m, and `by_teammates` every m's full record.
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from host_trainer.method.config import TrainConfig
from sim import bench as sim_bench

BENCH_CONFIG = dict(seed=0, matches=256, trial_seconds=10.0, decision_frames=6,
                    n_joint_teammates=3, sharing_period=1, pnn_relabel_period=1,
                    eval_period=1, curriculum=["tier2"])
"""10-s trials: the first ~3 s of a trial are the kick-off (no decisions), so most of a
trial is play; every trial ends with a synchronisation of the workers (sharing_period 1)."""


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {"nproc": os.cpu_count(), "cpu_model": sim_bench.cpu_model(),
            "python": platform.python_version(), "platform": platform.platform(),
            "load_average_1min_at_start": round(load[0], 2)}


def process_cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of a live process (Linux), None where unknown."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def worker_cpu_seconds(trainer: Any) -> list[float] | None:
    """CPU seconds so far of each worker process of a ParallelTrainer ([] for the
    single-process Trainer; None if a worker's time is unknown)."""
    procs = getattr(getattr(trainer, "pool", None), "_procs", [])
    times = [process_cpu_seconds(p.pid) for p in procs]
    return None if any(t is None for t in times) else [float(t) for t in times if t is not None]


def _time_workers(base: TrainConfig, blocks: int, period: int, tmp: Path) -> dict[str, Any]:
    """One m: 1 and 2 workers on `base`, alternating blocks; medians and block rates."""
    from host_trainer.training.parallel import ParallelTrainer, ProcessPool
    from host_trainer.training.train import Trainer

    tag = f"m{base.n_joint_teammates}"
    for w in (1, 2):
        (tmp / f"{tag}w{w}").mkdir()
    runs = {1: Trainer(replace(base, workers=1), tmp / f"{tag}w1"),
            2: ParallelTrainer(replace(base, workers=2), tmp / f"{tag}w2",
                               ProcessPool(replace(base, workers=2), 2))}
    rates: dict[int, list[float]] = {1: [], 2: []}
    frame_rates: dict[int, list[float]] = {1: [], 2: []}
    cpu_rates: dict[int, list[float]] = {1: [], 2: []}
    cpu_frame_rates: dict[int, list[float]] = {1: [], 2: []}
    try:
        for trainer in runs.values():
            trainer.step_trial()  # warm-up, untimed
        for _ in range(blocks):
            for w, trainer in runs.items():
                decisions = frames = 0
                own0, workers0 = time.process_time(), worker_cpu_seconds(trainer)
                t0 = time.perf_counter()
                for _ in range(period):
                    stats = trainer.step_trial()
                    decisions += stats.decisions
                    frames += stats.frames
                dt = time.perf_counter() - t0
                own, workers1 = time.process_time() - own0, worker_cpu_seconds(trainer)
                rates[w].append(decisions / dt)
                frame_rates[w].append(frames / dt)
                if workers0 is not None and workers1 is not None:
                    busiest = max((b - a for a, b in zip(workers0, workers1, strict=True)),
                                  default=0.0)
                    cpu_rates[w].append(decisions / max(own + busiest, 1e-9))
                    cpu_frame_rates[w].append(frames / max(own + busiest, 1e-9))
    finally:
        for trainer in runs.values():
            trainer.close()
    med = {w: statistics.median(r) for w, r in rates.items()}
    return {
        "decision_steps_per_s": {str(w): round(v, 1) for w, v in med.items()},
        "match_frames_per_s": {str(w): round(statistics.median(r), 1)
                               for w, r in frame_rates.items()},
        "speedup_2_vs_1": round(med[2] / med[1], 3),
        "cpu_decision_steps_per_s": {str(w): round(statistics.median(r), 1) if r else None
                                     for w, r in cpu_rates.items()},
        "cpu_speedup_2_vs_1": (round(statistics.median(cpu_rates[2])
                                     / statistics.median(cpu_rates[1]), 3)
                               if cpu_rates[1] and cpu_rates[2] else None),
        "cpu_match_frames_per_s": {str(w): round(statistics.median(r), 1) if r else None
                                   for w, r in cpu_frame_rates.items()},
        "block_rates": {str(w): [round(v, 1) for v in r] for w, r in rates.items()},
    }


def run(blocks: int = 3, quick: bool = False, matches: int | None = None) -> dict[str, Any]:
    """Time 1 and 2 workers on BENCH_CONFIG with m = 3 and m = 1 teammates (`matches`
    overrides its batch size); `quick` plays 1 block of shorter trials at 32 matches."""
    if blocks < 1:
        raise ValueError(f"blocks must be >= 1, got {blocks}")
    settings = dict(BENCH_CONFIG)
    if matches is not None:
        if matches < 2:
            raise ValueError(f"matches must be >= 2 (one per worker), got {matches}")
        settings["matches"] = matches
    if quick:  # a smoke run: one block of short trials at a small batch
        blocks, settings["trial_seconds"] = 1, 5.0
        if matches is None:
            settings["matches"] = 32
    period = int(settings["sharing_period"])  # type: ignore[call-overload]
    # never reach the last trial, so the end-of-run checkpoint is not timed
    base = TrainConfig(**settings, trials=1 + blocks * period + 1,  # type: ignore[arg-type]
                       checkpoint_period=10**6)
    result_machine = machine()
    by_m: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="mirosot-bench-train-") as tmp:
        for m in (3, 1):
            by_m[str(m)] = _time_workers(replace(base, n_joint_teammates=m), blocks, period,
                                         Path(tmp))
    return {
        **by_m["3"],
        "match_frames_per_s_by_teammates": {m: max(r["match_frames_per_s"].values())
                                            for m, r in by_m.items()},
        "by_teammates": by_m,
        "blocks": blocks, "trials_per_block": period,
        "config": {k: v for k, v in base.to_dict().items()
                   if k in (*settings, "trials")},
        "machine": result_machine,
        "command": "mirosot bench train" + (" --quick" if quick else "")
                   + (f" --blocks {blocks}" if blocks != 3 and not quick else "")
                   + (f" --matches {matches}" if matches is not None else ""),
        "definition": "decision steps = agent decisions (TrialStats.decisions); rate per "
                      "block of sharing_period trials incl. one worker synchronisation; "
                      "median over blocks; warm-up trial untimed; cpu_* rates divide by "
                      "the coordinator's CPU seconds plus the busiest worker's (the rate "
                      "when every worker has a core of its own); top-level "
                      "rates are m = 3's, match_frames_per_s_by_teammates the best "
                      "worker count's per m",
    }


def _worker_table(r: dict[str, Any]) -> list[str]:
    rates, frames = r["decision_steps_per_s"], r["match_frames_per_s"]
    lines = [
        "| workers | decision steps / s (median, wall clock) | match frames / s | block rates "
        "| decision steps / critical-path CPU s | match frames / critical-path CPU s |",
        "|---|---|---|---|---|---|",
    ]
    cpu = r.get("cpu_decision_steps_per_s", {})
    cpu_frames = r.get("cpu_match_frames_per_s", {})

    def fmt(v: float | None) -> str:
        return "n/a" if v is None else f"{v:.0f}"

    for w in ("1", "2"):
        blocks = ", ".join(f"{v:.0f}" for v in r["block_rates"][w])
        lines.append(f"| {w} | {rates[w]:.0f} | {frames[w]:.0f} | {blocks} | "
                     f"{fmt(cpu.get(w))} | {fmt(cpu_frames.get(w))} |")
    cpu_speedup = r.get("cpu_speedup_2_vs_1")
    lines += [
        "",
        f"Speed-up of 2 workers over 1, wall clock: **{r['speedup_2_vs_1']:.2f}x**; "
        "by critical-path CPU time (each worker on a core of its own): "
        f"**{'n/a' if cpu_speedup is None else f'{cpu_speedup:.2f}x'}**.",
    ]
    return lines


def markdown(result: dict[str, Any]) -> str:
    """benchmarks/train.md from a result of `run` (and, where a study added it, the
    side-by-side comparison with an earlier build: `side_by_side`)."""
    m, c = result["machine"], result["config"]
    lines = [
        "# Training throughput: 1 vs 2 rollout workers",
        "",
        f"Command: `{result['command']}` (JSON: `--json`; this page: `--record benchmarks`).",
        "",
    ]
    by_m = result.get("by_teammates") or {str(c["n_joint_teammates"]): result}
    for mates in sorted(by_m, reverse=True):
        lines += [f"## m = {mates} teammate(s) in the joint action", ""]
        lines += _worker_table(by_m[mates]) + [""]
    best = result.get("match_frames_per_s_by_teammates")
    if best:
        lines += ["Best match frames / s per m (`match_frames_per_s_by_teammates`): "
                  + ", ".join(f"m = {k}: **{v:.0f}**" for k, v in sorted(best.items())) + ".",
                  ""]
    side = result.get("side_by_side")
    if side:
        lines += [f"## Side by side with {side['baseline']}", "", side["text"], ""]
    lines += [
        f"Machine: {m['nproc']} CPUs ({m['cpu_model']}), Python {m['python']}, "
        f"{m['platform']}; 1-minute load average at the start {m['load_average_1min_at_start']}"
        " (the machine is shared, so other work competes for the same cores).",
        "",
        f"Run: {result['blocks']} blocks of {result['trials_per_block']} trials per worker "
        f"count after one warm-up trial; matches {c['matches']}, trial_seconds "
        f"{c['trial_seconds']}, decision_frames {c['decision_frames']}, opponent "
        f"{c['curriculum'][0]}.",
        "",
        f"Definition: {result['definition']}.",
        "",
    ]
    return "\n".join(lines)
