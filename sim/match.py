"""Play seeded matches between two teams and collect their numbers and a replay recording.

`play_match` runs a batch of independent matches frame by frame: the vision
model observes the world, each team turns its own frame into wheel commands,
the world steps. Statistics (see `sim.stats` for the definitions) are
counted for every match of the batch; the frame-by-frame recording for the
replay is kept for match 0 only.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.stats import MatchEvent, MatchStats
from sim.team import Team, last_actions

if TYPE_CHECKING:
    from sim.config import SimConfig, VisionConfig
    from sim.world import World

ANGLE_SCALE = 100  # the recording keeps headings in centiradians
JSON_DECIMALS = 4


@dataclass
class Recording:
    """Frames of one match: absolute poses, ball, score, clock, situation, action labels."""

    fps: float
    home: str
    away: str
    robots: list[np.ndarray] = field(default_factory=list)  # (2, 5, 3) per frame
    ball: list[np.ndarray] = field(default_factory=list)  # (2,)
    score: list[np.ndarray] = field(default_factory=list)  # (2,)
    time_s: list[float] = field(default_factory=list)
    half: list[int] = field(default_factory=list)
    situation: list[str] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)  # (2, 5) int

    def add(self, world: World, actions: np.ndarray, index: int = 0) -> None:
        self.robots.append(np.array(world.robots[index], dtype=np.float64))
        self.ball.append(np.array(world.ball_pos[index], dtype=np.float64))
        self.score.append(np.array(world.score[index], dtype=np.int64))
        self.time_s.append(float(world.time_s[index]))
        self.half.append(int(world.half[index]))
        self.situation.append(situation_label(world, index))
        self.actions.append(np.array(actions, dtype=np.int64))

    def __len__(self) -> int:
        return len(self.time_s)

    def compact(self, stride: int = 1) -> dict[str, Any]:
        """Every `stride`-th frame as small integers for the HTML replay (mm, centiradians)."""
        if stride < 1:
            raise ValueError(f"stride must be at least 1, got {stride}")
        picks = range(0, len(self), stride)
        frames = []
        for i in picks:
            robots = self.robots[i]
            poses = np.concatenate(
                (np.rint(robots[..., :2]), np.rint(robots[..., 2:3] * ANGLE_SCALE)), axis=-1
            ).astype(int)
            frames.append(
                [
                    round(self.time_s[i], 3),
                    self.half[i],
                    [int(v) for v in self.score[i]],
                    [int(v) for v in np.rint(self.ball[i])],
                    poses.reshape(2, 15).tolist(),
                    self.actions[i].reshape(10).tolist(),
                    self.situation[i],
                ]
            )
        return {
            "fps": self.fps / stride,
            "home": self.home,
            "away": self.away,
            "angle_scale": ANGLE_SCALE,
            "layout": ["time_s", "half", "score", "ball_xy", "robots[team][x,y,theta]*5",
                       "actions[team*5+robot]", "situation"],
            "frames": frames,
        }


def situation_label(world: World, index: int) -> str:
    """'play', or the situation's name and the team it favours, e.g. 'kickoff:0'."""
    situation = world.situation[index]
    name = getattr(situation, "name", None)
    if name is None:
        from sim.referee import Situation

        name = Situation(int(situation)).name
    name = name.lower()
    if name in ("play", "none"):
        return "play"
    return f"{name}:{int(world.situation_team[index])}"


@dataclass
class MatchResult:
    """The numbers of a batch of matches, and the recording of match 0."""

    home: str
    away: str
    seed: int
    batch: int
    fps: float
    frames: int
    time_s: np.ndarray  # (B,) match clock at the end
    score: np.ndarray  # (B, 2)
    possession: np.ndarray  # (B, 2) share of held frames
    possession_frames: np.ndarray  # (B, 2)
    attack_half: np.ndarray  # (B, 2) share of frames with the ball in the half the team attacks
    events: list[list[MatchEvent]]
    recording: Recording | None = None

    def goal_difference(self) -> np.ndarray:
        """`(B,)` home goals minus away goals."""
        return self.score[:, 0] - self.score[:, 1]

    def to_dict(self) -> dict[str, Any]:
        matches = []
        for b in range(self.batch):
            matches.append(
                {
                    "time_s": round(float(self.time_s[b]), JSON_DECIMALS),
                    "score": [int(v) for v in self.score[b]],
                    "possession": [round(float(v), JSON_DECIMALS) for v in self.possession[b]],
                    "possession_frames": [int(v) for v in self.possession_frames[b]],
                    "ball_in_attacking_half": [
                        round(float(v), JSON_DECIMALS) for v in self.attack_half[b]
                    ],
                    "events": [event.to_dict() for event in self.events[b]],
                }
            )
        return {
            "home": self.home,
            "away": self.away,
            "seed": self.seed,
            "batch": self.batch,
            "fps": self.fps,
            "frames": self.frames,
            "definitions": {
                "possession": "share of frames held by the team whose robot touched the ball "
                "last, among frames either team held",
                "ball_in_attacking_half": "share of frames with the ball in the half the team "
                "attacks (ends swap at half time)",
            },
            "matches": matches,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, sort_keys=True)


def _resolve(team: Team | str, config: SimConfig) -> Team:
    if not isinstance(team, str):
        return team
    from sim.drive import DriveLimits
    from sim.opponents import make_team

    return make_team(team, limits=DriveLimits.from_config(config), fps=config.fps)


def derive_seeds(seed: int) -> list[int]:
    """Independent seeds for the world, the vision model and the two teams."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return [int(s) for s in np.random.SeedSequence(int(seed)).generate_state(4)]


def play_match(
    home: Team | str,
    away: Team | str,
    seconds: float | None = None,
    seed: int = 0,
    batch: int = 1,
    config: SimConfig | None = None,
    vision: VisionConfig | None = None,
    record: bool = True,
    perfect_vision: bool = False,
) -> MatchResult:
    """Play `batch` seeded matches of `home` (team 0) against `away` (team 1).

    `seconds` of match time, or the full match (two halves) when None. Teams
    see the default noisy `VisionConfig` unless `vision` is given, or the true
    state with `perfect_vision`. The same arguments give the same result.
    """
    from sim.config import SimConfig, VisionConfig
    from sim.vision import VisionModel
    from sim.world import World

    config = config or SimConfig()
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch must be a positive integer, got {batch!r}")
    if seconds is None:
        seconds = 2.0 * config.half_seconds
    if not math.isfinite(seconds) or seconds <= 0:
        raise ValueError(f"seconds must be a positive number of match seconds, got {seconds}")
    world_seed, vision_seed, home_seed, away_seed = derive_seeds(seed)
    home_team, away_team = _resolve(home, config), _resolve(away, config)
    world = World(config, batch, world_seed)
    world.reset()
    eyes = VisionModel(vision or VisionConfig(), batch, vision_seed)
    home_team.reset(batch, home_seed)
    away_team.reset(batch, away_seed)
    stats = MatchStats(batch)
    recording = Recording(config.fps, home_team.name, away_team.name) if record else None

    frames = int(round(seconds * config.fps))
    played = 0
    for _ in range(frames):
        if perfect_vision:
            frame0, frame1 = world.true_frame(0), world.true_frame(1)
        else:
            frame0, frame1 = eyes.observe(world)
        commands = np.stack((home_team.act(frame0), away_team.act(frame1)), axis=1)
        active = ~np.asarray(world.finished, dtype=bool)
        info = world.step(commands)
        played += 1
        ball_x = world.ball_pos[:, 0]
        ball_x_team = np.stack((world.team_sign(0) * ball_x, world.team_sign(1) * ball_x), axis=1)
        stats.update(np.asarray(info.ball_touch), ball_x_team,
                     np.asarray(info.situation_started, dtype=bool), active)
        _collect_events(stats, world, info, active)
        if recording is not None:
            actions = np.stack(
                (last_actions(home_team, batch)[0], last_actions(away_team, batch)[0])
            )
            recording.add(world, actions)
        if np.all(world.finished):
            break

    return MatchResult(
        home=home_team.name,
        away=away_team.name,
        seed=seed,
        batch=batch,
        fps=config.fps,
        frames=played,
        time_s=np.array(world.time_s, dtype=np.float64),
        score=np.array(world.score, dtype=np.int64),
        possession=stats.possession_share(),
        possession_frames=stats.possession_frames.copy(),
        attack_half=stats.attack_half_share(),
        events=stats.events,
        recording=recording,
    )


def _collect_events(stats: MatchStats, world: World, info: Any, active: np.ndarray) -> None:
    """Add the goals, situation starts and fouls of this step (only where they happened)."""
    goals = np.asarray(info.goals) * active[:, None]
    for b, team in zip(*np.nonzero(goals), strict=True):
        stats.add_event(int(b), MatchEvent(
            float(world.time_s[b]), int(world.half[b]), "goal", int(team),
            score=(int(world.score[b, 0]), int(world.score[b, 1])),
        ))
    from sim.referee import FOUL_NAMES, FOUL_NONE

    fouls = np.where(active, np.asarray(info.fouls), FOUL_NONE)
    started = np.asarray(info.situation_started, dtype=bool) & active
    for b in np.nonzero(started | (fouls != FOUL_NONE))[0]:
        name, _, team = situation_label(world, int(b)).partition(":")
        time_s, half = float(world.time_s[b]), int(world.half[b])
        if fouls[b] != FOUL_NONE:
            # the foul's victim gets the situation; the foul itself is charged to the other team
            foul = FOUL_NAMES.get(int(fouls[b]), f"foul {int(fouls[b])}")
            stats.add_event(int(b), MatchEvent(time_s, half, "foul", 1 - int(team or 0),
                                               detail=foul))
        stats.add_event(int(b), MatchEvent(time_s, half, "situation", int(team or -1),
                                           detail=name))
