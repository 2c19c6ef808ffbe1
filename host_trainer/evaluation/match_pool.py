"""Evaluation matches in large mixed batches, spread over processes.

`mirosot eval` plays N matches against each of several opponents. Played one opponent
at a time in batches of N, a frame costs a few milliseconds of fixed numpy work for a
batch of 20; so the matches of every opponent are planned together
(`plan` = [(opponent, match id), ...]), cut into chunks (`chunks`), and each chunk is one
batch of the simulator in which every opponent plays its own rows (`MixedTeam`), in a
worker process of its own. Match k of every opponent is seeded by (seed, k) alone
(sim/streams.py: vision noise, tier1's waypoints), so a match plays the same in any
chunk, in any process: the result does not depend on how the plan is cut (tested).

A chunk returns per-match numbers (score, possession and half frames, frames played),
per-opponent attempt counts and the engine decisions of each match; `merge` joins the
chunks' numbers per opponent in match order.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.engine_team import DecisionLog, EngineTeam, opponent_team

MAX_CHUNK = 128
"""At most this many matches in one batch (memory, and the time one chunk holds a core)."""


def plan(opponents: list[str], matches: int) -> list[tuple[str, int]]:
    """Every (opponent, match id) of an evaluation, opponent by opponent."""
    return [(o, k) for o in opponents for k in range(matches)]


def chunks(items: list[tuple[str, int]], workers: int) -> list[list[tuple[str, int]]]:
    """The plan cut into contiguous chunks: at least one per worker, at most MAX_CHUNK
    matches each, as even as possible."""
    n = max(workers, math.ceil(len(items) / MAX_CHUNK), 1)
    n = min(n, len(items))
    base, extra = divmod(len(items), n)
    out, start = [], 0
    for c in range(n):
        size = base + (1 if c < extra else 0)
        out.append(items[start:start + size])
        start += size
    return out


class MixedTeam:
    """Several opponents in one batch: each plays its contiguous rows of the frame."""

    name = "mixed"

    def __init__(self, groups: list[tuple[Any, slice]]) -> None:
        self.groups = groups
        self.batch = max(s.stop for _, s in groups)

    def act(self, frame: Any) -> np.ndarray:
        from sim.vision import VisionFrame

        out = np.empty((frame.batch, 5, 2))
        for team, rows in self.groups:
            part = VisionFrame(frame.ball[rows], frame.ours[rows], frame.theirs[rows],
                               frame.game_state[rows])
            out[rows] = team.act(part)
        return out

    @property
    def last_actions(self) -> np.ndarray:
        from sim.team import last_actions

        out = np.zeros((self.batch, 5), dtype=np.int8)
        for team, rows in self.groups:
            out[rows] = last_actions(team, rows.stop - rows.start)
        return out


@dataclass
class ChunkResult:
    """What one chunk played, per match (rows in the chunk's plan order)."""

    items: list[tuple[str, int]]
    score: np.ndarray  # (n, 2)
    possession_frames: np.ndarray  # (n, 2)
    attack_half_frames: np.ndarray  # (n,)
    frames: np.ndarray  # (n,)
    attempts: dict[str, np.ndarray]  # attempts, successes, discarded: (n, 7) per match
    logs: dict[str, DecisionLog]  # opponent -> decisions, `match` = the match id
    recording: Any = None


def _team_view(xy: np.ndarray, sign: np.ndarray) -> np.ndarray:
    return xy * sign.reshape(-1, *([1] * (xy.ndim - 1)))


def play_chunk(tables: bytes, items: list[tuple[str, int]], seed: int, seconds: float,
               record: tuple[str, int] | None = None) -> ChunkResult:
    """Play the chunk's matches as one batch (our team: the C engine per match, as on
    site); `record` = the (opponent, match id) whose frames are recorded, if here."""
    from host_trainer.evaluation.attempts import AttemptTracker, FrameEvidence
    from sim.config import SimConfig, VisionConfig
    from sim.drive import DriveLimits
    from sim.match import Recording, derive_seeds
    from sim.stats import MatchStats
    from sim.team import last_actions
    from sim.vision import VisionModel
    from sim.world import World

    config = SimConfig()
    world_seed, vision_seed, home_seed, away_seed = derive_seeds(seed)
    b = len(items)
    ids = [k for _, k in items]
    world = World(config, b, world_seed)
    eyes = VisionModel(VisionConfig(), b, vision_seed, match_ids=ids)
    home = EngineTeam(tables, name="engine", record_decisions=True)
    home.reset(b, home_seed)
    groups: list[tuple[Any, slice]] = []
    names: list[tuple[str, slice]] = []
    start = 0
    while start < b:
        name = items[start][0]
        stop = start
        while stop < b and items[stop][0] == name:
            stop += 1
        team = opponent_team(name, DriveLimits.from_config(config), config.fps)
        rows = slice(start, stop)
        if hasattr(team, "match_ids"):  # a scripted tier: its random numbers per match
            team.reset(stop - start, away_seed, match_ids=ids[rows])
        else:
            team.reset(stop - start, away_seed)
        groups.append((team, rows))
        names.append((name, rows))
        start = stop
    away = MixedTeam(groups)
    stats = MatchStats(b)
    attempts = AttemptTracker(b, config.fps)
    rec_row = items.index(record) if record is not None and record in items else None
    recording = Recording(config.fps, home.name, record[0]) if rec_row is not None else None

    for _ in range(int(round(seconds * config.fps))):
        frame0, frame1 = eyes.observe(world)
        commands = np.stack((home.act(frame0), away.act(frame1)), axis=1)
        in_play = np.asarray(frame0.game_state) == 1
        active = ~np.asarray(world.finished, dtype=bool)
        info = world.step(commands)
        sign = world.team_sign(0)
        ball_team = _team_view(world.ball_pos, sign)
        ball_x = world.ball_pos[:, 0]
        stats.update(np.asarray(info.ball_touch),
                     np.stack((world.team_sign(0) * ball_x, world.team_sign(1) * ball_x), axis=1),
                     np.asarray(info.situation_started, dtype=bool), active)
        attempts.update(FrameEvidence(
            touch=np.asarray(info.ball_touch, dtype=bool), goals=np.asarray(info.goals),
            stoppage=np.asarray(info.situation_started, dtype=bool), ball=ball_team,
            ball_vel=_team_view(world.ball_vel, sign),
            ours=_team_view(world.robots[:, 0, :, :2], sign),
            actions=np.asarray(home.last_actions[:, 1:5]), in_play=in_play, live=active))
        if recording is not None and rec_row is not None:
            both = np.stack((last_actions(home, b)[rec_row], away.last_actions[rec_row]))
            recording.add(world, both, index=rec_row)
        if np.all(world.finished):
            break
    attempts.finish()

    logs: dict[str, DecisionLog] = {name: DecisionLog() for name, _ in names}
    log = home.log
    for n in range(len(log)):
        row = log.match[n]
        name, k = items[row]
        out = logs[name]
        out.match.append(k)
        out.frame.append(log.frame[n])
        out.states.append(log.states[n])
        out.valid.append(log.valid[n])
        out.posteriors.append(log.posteriors[n])
        out.actions.append(log.actions[n])
    return ChunkResult(
        items=list(items), score=np.asarray(world.score).copy(),
        possession_frames=stats.possession_frames.copy(),
        attack_half_frames=stats.attack_half_frames[:, 0].copy(),
        frames=stats.frames_per_match.copy(),
        attempts={"attempts": attempts.match_attempts, "successes": attempts.match_successes,
                  "discarded": attempts.match_discarded},
        logs=logs, recording=recording)


def _play_chunk_args(args: tuple[Any, ...]) -> ChunkResult:
    return play_chunk(*args)


def resolve_workers(workers: int, jobs: int) -> int:
    """0 = every local core; never more processes than chunks of work."""
    if workers < 0:
        raise ValueError(f"workers must be >= 0, got {workers}")
    w = workers or os.cpu_count() or 1
    return max(1, min(w, jobs))


def play_plan(tables: bytes, items: list[tuple[str, int]], seed: int, seconds: float,
              workers: int = 0, record: tuple[str, int] | None = None) -> list[ChunkResult]:
    """Play every (opponent, match id) of `items` in chunks over `workers` processes (0 =
    every core; 1 = this process). The chunks' results in plan order."""
    w = resolve_workers(workers, len(items))
    parts = chunks(items, w)
    jobs = [(tables, part, seed, seconds, record) for part in parts]
    if w == 1:
        return [_play_chunk_args(j) for j in jobs]
    with multiprocessing.get_context("spawn").Pool(w) as pool:
        return pool.map(_play_chunk_args, jobs, chunksize=1)


@dataclass
class OpponentNumbers:
    """One opponent's matches, joined over the chunks, in match order."""

    score: np.ndarray  # (N, 2)
    possession_frames: np.ndarray  # (N, 2)
    attack_half_frames: np.ndarray  # (N,)
    frames: np.ndarray  # (N,)
    attempts: dict[str, np.ndarray]
    log: DecisionLog
    recording: Any = None


def merge(results: list[ChunkResult], opponent: str) -> OpponentNumbers:
    """The numbers of `opponent`'s matches from every chunk, ordered by match id; its
    decisions ordered by (match id, frame)."""
    rows: list[tuple[int, int, int]] = []  # (match id, chunk, row)
    for c, res in enumerate(results):
        rows += [(k, c, r) for r, (name, k) in enumerate(res.items) if name == opponent]
    rows.sort()
    if not rows:
        raise ValueError(f"no match of {opponent!r} in the results")

    def pick(attr: str) -> np.ndarray:
        return np.stack([getattr(results[c], attr)[r] for _, c, r in rows])

    def pick_attempts(key: str) -> np.ndarray:
        return np.stack([results[c].attempts[key][r] for _, c, r in rows])

    counts = {key: pick_attempts(key).sum(axis=0)
              for key in ("attempts", "successes", "discarded")}
    entries: list[tuple[int, int, int, int]] = []
    for c, res in enumerate(results):
        log = res.logs.get(opponent)
        if log is not None:
            entries += [(log.match[n], log.frame[n], c, n) for n in range(len(log))]
    entries.sort()
    log = DecisionLog()
    for k, frame, c, n in entries:
        src = results[c].logs[opponent]
        log.match.append(k)
        log.frame.append(frame)
        log.states.append(src.states[n])
        log.valid.append(src.valid[n])
        log.posteriors.append(src.posteriors[n])
        log.actions.append(src.actions[n])
    recording = next((res.recording for res in results if res.recording is not None
                      and res.recording.away == opponent), None)
    return OpponentNumbers(score=pick("score"), possession_frames=pick("possession_frames"),
                           attack_half_frames=pick("attack_half_frames"), frames=pick("frames"),
                           attempts=counts, log=log, recording=recording)


T_975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042)
"""Student's t 97.5 % quantiles for 1..30 degrees of freedom."""


def t_quantile_975(df: int) -> float:
    """The two-sided 95 % t quantile; beyond 30 degrees of freedom the Cornish-Fisher
    expansion around z = 1.95996 (error < 1e-4 there)."""
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    if df <= len(T_975):
        return T_975[df - 1]
    z = 1.959964
    return (z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)
            + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * df**3))


def mean_ci95(values: np.ndarray) -> list[float] | None:
    """[low, high] of the 95 % interval of the mean (Student's t); None for < 2 values."""
    v = np.asarray(values, dtype=np.float64)
    if v.size < 2:
        return None
    half = t_quantile_975(v.size - 1) * float(v.std(ddof=1)) / math.sqrt(v.size)
    return [float(v.mean() - half), float(v.mean() + half)]
