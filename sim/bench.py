"""Simulator speed, measured (never asserted in tests): `mirosot bench sim`.

Definitions (frames counted across the batch: B matches stepping one frame
each count B frames):

- physics_frames_per_s: `World.step` alone at B = 256 with random wheel
  commands, no vision and no decisions: B x steps / wall seconds.
- match_frames_per_s: `play_match("tier3", "tier3", batch=256, record=False)`
  (kick-off positioning shortened to 0.25 s so the frames timed are mostly
  play): vision model, both teams' decisions, physics, referee and
  statistics: B x frames played / wall seconds of the whole call.
- single_match_frames_per_s: the same at B = 1.
- scaling: both rates at B = 1, 16, 64, 256, 1024.

Each figure is the median of `repeats` timed runs after one warm-up run.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from typing import IO, Any

import numpy as np

BATCHES = (1, 16, 64, 256, 1024)
QUICK_BATCHES = (1, 4)
MAIN_BATCH = 256
BENCH_PLACEMENT_SECONDS = 0.25


def _physics_rate(batch: int, steps: int, seed: int = 0) -> float:
    from sim.config import SimConfig
    from sim.world import World

    config = SimConfig()
    world = World(config, batch, seed)
    world.reset()
    rng = np.random.default_rng(seed)
    limit = config.wheel_speed_max_mm_s
    commands = rng.uniform(-limit, limit, size=(steps, batch, 2, 5, 2))
    start = time.perf_counter()
    for k in range(steps):
        world.step(commands[k])
    return batch * steps / (time.perf_counter() - start)


def _match_rate(batch: int, seconds: float, seed: int = 0) -> float:
    from sim.config import SimConfig
    from sim.match import play_match

    # A short kick-off positioning phase, so that the timed frames are mostly play.
    config = SimConfig(placement_seconds=BENCH_PLACEMENT_SECONDS)
    start = time.perf_counter()
    result = play_match("tier3", "tier3", seconds=seconds, seed=seed, batch=batch,
                        config=config, record=False)
    return batch * result.frames / (time.perf_counter() - start)


def _median_rate(fn: Any, repeats: int, *args: Any) -> float:
    fn(*args)  # warm-up: imports, caches, allocations
    return float(statistics.median(fn(*args) for _ in range(repeats)))


def _frames_for(batch: int, budget_frames: int, least: int, most: int) -> int:
    """Steps to time at `batch`: about `budget_frames` batch-frames, `least` to `most`."""
    return int(np.clip(budget_frames // batch, least, most))


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), for the benchmark records."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine() -> dict[str, Any]:
    return {"nproc": os.cpu_count(), "cpu_model": cpu_model(),
            "python": platform.python_version(), "numpy": np.__version__}


def run_benchmarks(repeats: int = 5, quick: bool = False,
                   progress: IO[str] | None = None) -> dict[str, Any]:
    """All figures as one JSON-ready dict."""
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    batches = QUICK_BATCHES if quick else BATCHES
    physics_budget = 200 if quick else 40_000
    match_budget = 80 if quick else 40_000
    least = 10 if quick else 120
    main_batch = QUICK_BATCHES[-1] if quick else MAIN_BATCH

    def note(text: str) -> None:
        if progress is not None:
            print(text, file=progress, flush=True)

    from sim.config import SimConfig

    fps = SimConfig().fps
    scaling: dict[str, dict[str, float]] = {}
    for batch in batches:
        steps = _frames_for(batch, physics_budget, least, most=1_000)
        match_steps = _frames_for(batch, match_budget, least, most=300)
        physics = _median_rate(_physics_rate, repeats, batch, steps)
        match = _median_rate(_match_rate, repeats, batch, match_steps / fps)
        scaling[str(batch)] = {"physics_frames_per_s": round(physics),
                               "match_frames_per_s": round(match)}
        note(f"B={batch}: physics {physics:,.0f} frames/s, match {match:,.0f} frames/s")
    if str(main_batch) not in scaling:
        raise RuntimeError("the main batch size must be among the scaling batches")
    return {
        "physics_frames_per_s": scaling[str(main_batch)]["physics_frames_per_s"],
        "match_frames_per_s": scaling[str(main_batch)]["match_frames_per_s"],
        "single_match_frames_per_s": scaling["1"]["match_frames_per_s"],
        "batch": main_batch,
        "repeats": repeats,
        "statistic": "median",
        "scaling": scaling,
        "definitions": {
            "physics_frames_per_s": "World.step with random commands, B matches x steps / s",
            "match_frames_per_s": "play_match tier3 vs tier3 (vision, decisions, physics, "
            "referee, stats), B x frames / s",
            "single_match_frames_per_s": "the same at B = 1",
        },
        "machine": machine(),
        "command": "mirosot bench sim --json" + (" --quick" if quick else ""),
    }
