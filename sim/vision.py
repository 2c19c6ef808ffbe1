"""What a team's overhead vision system reports, per frame, in the team's own field frame.

`VisionFrame` is the batched frame of docs/contracts.md. `VisionModel` turns the
true world state into what each team's camera would see: Gaussian noise on
positions and headings, a latency of a set number of frames (a ring buffer of
past true states) and per-object drop-outs, drawn per match
(`sim.streams.MatchStreams`: match i's noise depends on the seed and its own id only,
not on the batch it runs in). The game state is the referee's call, which does not
travel through the camera, so it is the current one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sim.config import VisionConfig
from sim.streams import MatchStreams

# per match and frame: team 0's then team 1's draws (robot x, y; heading; ball x, y)
_NORMALS_PER_TEAM = 2 * 5 * 2 + 2 * 5 + 2
_UNIFORMS_PER_TEAM = 2 * 5 + 1


class TrueWorld(Protocol):
    """What the camera sees of `sim.world.World` (named here, so vision does not import
    the world that imports it)."""

    batch: int
    robots: np.ndarray  # (B, 2, 5, 3) x, y, heading
    ball_pos: np.ndarray  # (B, 2)

    def team_sign(self, team: int) -> np.ndarray: ...

    def game_state_codes(self, team: int) -> np.ndarray: ...


@dataclass
class VisionFrame:
    """One team's view of a batch of matches (docs/contracts.md), own goal at -x."""

    ball: np.ndarray
    """(B, 3) seen, x mm, y mm."""
    ours: np.ndarray
    """(B, 5, 4) seen, x mm, y mm, theta rad; robot 0 is the goalkeeper."""
    theirs: np.ndarray
    """(B, 5, 4) the opponents, same layout."""
    game_state: np.ndarray
    """(B,) int game-state code of docs/contracts.md."""

    @property
    def batch(self) -> int:
        return int(self.ball.shape[0])


def make_frame(
    robots: np.ndarray,
    ball: np.ndarray,
    robot_seen: np.ndarray,
    ball_seen: np.ndarray,
    sign: np.ndarray,
    game_state: np.ndarray,
    team: int,
) -> VisionFrame:
    """A team's frame from absolute state.

    robots (B, 2, 5, 3) absolute, ball (B, 2), robot_seen (B, 2, 5) bool, ball_seen (B,)
    bool, sign (B,) the team's `team_sign` (-1 turns the field by pi). Unseen objects get
    seen = 0 and zeros elsewhere.
    """
    b = ball.shape[0]
    s = sign[:, None]
    out_ball = np.zeros((b, 3))
    out_ball[:, 0] = ball_seen
    out_ball[:, 1] = np.where(ball_seen, s[:, 0] * ball[:, 0], 0.0)
    out_ball[:, 2] = np.where(ball_seen, s[:, 0] * ball[:, 1], 0.0)
    order = (team, 1 - team)
    views = []
    for t in order:
        seen = robot_seen[:, t]
        rows = np.zeros((b, 5, 4))
        theta = np.where(s > 0, robots[:, t, :, 2], robots[:, t, :, 2] + np.pi)
        theta = (theta + np.pi) % (2.0 * np.pi) - np.pi
        rows[..., 0] = seen
        rows[..., 1] = np.where(seen, s * robots[:, t, :, 0], 0.0)
        rows[..., 2] = np.where(seen, s * robots[:, t, :, 1], 0.0)
        rows[..., 3] = np.where(seen, theta, 0.0)
        views.append(rows)
    return VisionFrame(out_ball, views[0], views[1], np.asarray(game_state, dtype=np.int64))


class VisionModel:
    """Noisy, late and lossy vision for both teams of a batch of matches."""

    def __init__(self, config: VisionConfig | None = None, batch: int = 1, seed: int = 0,
                 match_ids: Sequence[int] | None = None) -> None:
        """`match_ids` (default 0..batch-1) name the matches of the batch: match m draws
        from (seed, m) whatever batch it is in."""
        if isinstance(batch, bool) or not isinstance(batch, int | np.integer) or batch < 1:
            raise ValueError(f"batch must be an integer >= 1, got {batch!r}")
        ids = list(range(int(batch))) if match_ids is None else [int(m) for m in match_ids]
        if len(ids) != int(batch):
            raise ValueError(f"match_ids has {len(ids)} entries for a batch of {batch}")
        self.config = config or VisionConfig()
        self.batch = int(batch)
        self.seed = seed
        depth = self.config.latency_frames + 1
        self._robots = np.zeros((depth, self.batch, 2, 5, 3))
        self._ball = np.zeros((depth, self.batch, 2))
        self._count = 0
        self.streams = MatchStreams(seed, ids, 2 * _NORMALS_PER_TEAM, 2 * _UNIFORMS_PER_TEAM)

    def reset(self) -> None:
        """Forget the past frames and restart the random streams from the seed."""
        self._count = 0
        self.streams.reset()

    def _remember(self, world: TrueWorld) -> tuple[np.ndarray, np.ndarray]:
        """Store the current truth; return the one `latency_frames` old (or the oldest)."""
        depth = self._robots.shape[0]
        if world.batch != self.batch:
            raise ValueError(f"world batch {world.batch} != vision batch {self.batch}")
        if self._count == 0:
            # Before there is a past, the past is the present.
            self._robots[:] = world.robots
            self._ball[:] = world.ball_pos
        slot = self._count % depth
        self._robots[slot] = world.robots
        self._ball[slot] = world.ball_pos
        self._count += 1
        old = (slot + 1) % depth  # the oldest entry is latency_frames behind
        return self._robots[old], self._ball[old]

    def observe(self, world: TrueWorld) -> tuple[VisionFrame, VisionFrame]:
        """(team 0's view, team 1's view) of the world now, with noise, latency, drop-outs.

        Each team has its own camera, so the two views draw independent noise.
        """
        robots, ball = self._remember(world)
        cfg = self.config
        b = self.batch
        normal, uniform = self.streams.next()
        frames = []
        for team in (0, 1):
            z = normal[:, team * _NORMALS_PER_TEAM:(team + 1) * _NORMALS_PER_TEAM]
            u = uniform[:, team * _UNIFORMS_PER_TEAM:(team + 1) * _UNIFORMS_PER_TEAM]
            noisy = robots.copy()
            noisy[..., :2] += cfg.pos_sigma_mm * z[:, :20].reshape(b, 2, 5, 2)
            noisy[..., 2] += cfg.angle_sigma_rad * z[:, 20:30].reshape(b, 2, 5)
            noisy_ball = ball + cfg.pos_sigma_mm * z[:, 30:32]
            robot_seen = u[:, :10].reshape(b, 2, 5) >= cfg.robot_dropout
            ball_seen = u[:, 10] >= cfg.ball_dropout
            frames.append(
                make_frame(noisy, noisy_ball, robot_seen, ball_seen, world.team_sign(team),
                           world.game_state_codes(team), team)
            )
        return frames[0], frames[1]
