"""Per-match statistics accumulated frame by frame over a batch of matches.

Definitions:

- **possession**: in each frame the ball belongs to the team whose robot
  touched it last (`StepInfo.ball_touch`); a frame where both teams touch it
  keeps the previous owner; before the first touch, and from the start of a
  referee situation until the next touch, nobody holds it. A team's
  possession share is its frames divided by the frames that either team held
  (the paper's CT_H / (CT_H + CT_O)); `possession_frames` keeps the counts.
- **ball in the opponent half**: the share of frames in which the ball's
  centre is in the half that team attacks (x > 0 in that team's frame, so
  the swap of ends at half time is accounted for).
- **events**: goals (time, half, scoring team, score after), the start of
  each referee situation (time, name, team it favours) and fouls.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

NOBODY = -1


@dataclass
class MatchEvent:
    """One thing the referee saw: a goal, a situation, a foul."""

    time_s: float
    half: int
    kind: str  # "goal", "situation" or "foul"
    team: int  # the scoring team, the favoured team, or -1
    detail: str = ""
    score: tuple[int, int] | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "time_s": round(self.time_s, 4),
            "half": self.half,
            "kind": self.kind,
            "team": self.team,
        }
        if self.detail:
            out["detail"] = self.detail
        if self.score is not None:
            out["score"] = list(self.score)
        return out


@dataclass
class MatchStats:
    """Running counters for `batch` matches; feed it every frame with `update`."""

    batch: int
    frames: int = 0
    owner: np.ndarray = field(init=False)
    possession_frames: np.ndarray = field(init=False)
    attack_half_frames: np.ndarray = field(init=False)
    frames_per_match: np.ndarray = field(init=False)
    events: list[list[MatchEvent]] = field(init=False)

    def __post_init__(self) -> None:
        if self.batch < 1:
            raise ValueError(f"batch must be at least 1, got {self.batch}")
        self.owner = np.full(self.batch, NOBODY, dtype=np.int8)
        self.possession_frames = np.zeros((self.batch, 2), dtype=np.int64)
        self.attack_half_frames = np.zeros((self.batch, 2), dtype=np.int64)
        self.frames_per_match = np.zeros(self.batch, dtype=np.int64)
        self.events = [[] for _ in range(self.batch)]

    def update(
        self,
        touch: np.ndarray,
        ball_x_team: np.ndarray,
        situation_started: np.ndarray,
        active: np.ndarray,
    ) -> None:
        """Count one frame.

        `touch (B, 2, 5)` robot-ball contacts of the step, `ball_x_team (B, 2)` the
        ball's x in each team's frame, `situation_started (B,)` and `active (B,)`
        (matches not finished yet; finished matches are not counted).
        """
        touched = touch.any(axis=2)  # (B, 2)
        only0 = touched[:, 0] & ~touched[:, 1]
        only1 = touched[:, 1] & ~touched[:, 0]
        owner = np.where(only0, 0, np.where(only1, 1, self.owner))
        owner = np.where(situation_started & ~touched.any(axis=1), NOBODY, owner)
        self.owner = owner.astype(np.int8)
        counted = active[:, None]
        self.possession_frames += (self.owner[:, None] == np.arange(2)[None, :]) & counted
        self.attack_half_frames += (ball_x_team > 0.0) & counted
        self.frames_per_match += active
        self.frames += 1

    def add_event(self, match: int, event: MatchEvent) -> None:
        self.events[match].append(event)

    def possession_share(self) -> np.ndarray:
        """`(B, 2)` share of held frames per team; 0.5/0.5 when nobody ever held the ball."""
        held = self.possession_frames.sum(axis=1, keepdims=True)
        # CT_H / (CT_H + CT_O): the paper's possession times (Eq 29 uses their ratio)
        return np.where(held > 0, self.possession_frames / np.maximum(held, 1), 0.5)

    def attack_half_share(self) -> np.ndarray:
        """`(B, 2)` share of frames with the ball in the half each team attacks."""
        return self.attack_half_frames / np.maximum(self.frames_per_match, 1)[:, None]
