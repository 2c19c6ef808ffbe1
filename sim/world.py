"""Batched MiroSot world: B independent 5 vs 5 matches stepped together.

State lives in numpy arrays in the absolute frame (the field frame of team 0
in the first half). `step` applies one frame of wheel commands: physics
(sim.physics), then the referee (sim.referee). Nothing loops over matches or
robots; a single match is the batch of one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.config import SimConfig
from sim.physics import Geometry, step_physics
from sim.referee import (
    FOUL_NONE,
    STATE_STOP,
    Referee,
    Situation,
    code_for,
    default_placements,
    enforce_placement,
    move_off_ball,
    team_sign,
)
from sim.vision import VisionFrame, make_frame


@dataclass
class StepInfo:
    """What happened during one `World.step`, per match."""

    goals: np.ndarray
    """(B, 2) int goals scored this frame by team 0 and team 1."""
    nonfinite_commands: np.ndarray
    """(B,) int NaN or infinite wheel commands received (they were used as zero)."""
    situation_started: np.ndarray
    """(B,) bool a referee situation was called this frame (its positioning phase began)."""
    kicked_off: np.ndarray
    """(B,) bool a positioning phase ended this frame and play resumed."""
    ball_touch: np.ndarray
    """(B, 2, 5) bool robots whose square came within 1 mm of the ball this frame."""
    fouls: np.ndarray
    """(B,) int foul code of sim.referee (FOUL_*) called this frame, or -1."""
    half_ended: np.ndarray
    """(B,) bool the half ended this frame (at the end of the second the match finished)."""
    robots_moved: np.ndarray
    """(B, 2, 5) bool robots the referee moved to a default pose this frame."""


class World:
    """B matches of MiroSot 5 vs 5; see the module docstring and docs/sim.md."""

    def __init__(self, config: SimConfig | None = None, batch: int = 1, seed: int = 0) -> None:
        if isinstance(batch, bool) or not isinstance(batch, int | np.integer) or batch < 1:
            raise ValueError(f"batch must be an integer >= 1, got {batch!r}")
        self.config = config or SimConfig()
        self.batch = int(batch)
        # The physics and the referee draw no random numbers; the seed is kept so that a
        # world and the vision model / teams built beside it can share one.
        self.seed = int(seed)
        self.geom = Geometry.from_config(self.config)
        b = self.batch
        self.robots = np.zeros((b, 2, 5, 3))
        self.wheels = np.zeros((b, 2, 5, 2))
        self.ball_pos = np.zeros((b, 2))
        self.ball_vel = np.zeros((b, 2))
        self.score = np.zeros((b, 2), dtype=np.int64)
        self.half = np.zeros(b, dtype=np.int64)
        self.time_s = np.zeros(b)
        self.frame = np.zeros(b, dtype=np.int64)
        self.finished = np.zeros(b, dtype=bool)
        self.situation = np.zeros(b, dtype=np.int64)
        self.situation_team = np.zeros(b, dtype=np.int64)
        self.situation_time_s = np.zeros(b)
        self.referee = Referee(self.config, b)
        self.reset()

    # --- state ------------------------------------------------------------------

    def reset(self) -> None:
        """Every match at the first-half kick-off, team 0 kicking off, robots placed."""
        self.score[:] = 0
        self.half[:] = 0
        self.time_s[:] = 0.0
        self.frame[:] = 0
        self.finished[:] = False
        self.wheels[:] = 0.0
        self.ball_vel[:] = 0.0
        self.referee.reset()
        everyone = np.ones(self.batch, dtype=bool)
        self._call(everyone, np.full(self.batch, int(Situation.KICKOFF)),
                   np.zeros(self.batch, dtype=np.int64), teleport=True)

    def team_sign(self, team: int) -> np.ndarray:
        """(B,) +1/-1: multiply absolute x, y by it to get `team`'s own frame (theta + pi
        where it is -1)."""
        _check_team(team)
        return team_sign(team, self.half)

    def game_state_codes(self, team: int) -> np.ndarray:
        """(B,) team-relative game-state codes of docs/contracts.md."""
        _check_team(team)
        codes = code_for(self.situation, self.situation_team, team)
        return np.where(self.finished, STATE_STOP, codes)

    def true_frame(self, team: int) -> VisionFrame:
        """`team`'s view without noise, latency or drop-outs."""
        _check_team(team)
        b = self.batch
        return make_frame(self.robots, self.ball_pos, np.ones((b, 2, 5), dtype=bool),
                          np.ones(b, dtype=bool), self.team_sign(team),
                          self.game_state_codes(team), team)

    # --- dynamics ---------------------------------------------------------------

    def step(self, commands: np.ndarray) -> StepInfo:
        """Advance every match one frame with wheel commands (B, 2, 5, 2) mm/s (left, right,
        body frame). Out-of-range commands are clamped; NaN/inf count as zero."""
        b = self.batch
        cfg = self.config
        commands = np.asarray(commands, dtype=float)
        if commands.shape != (b, 2, 5, 2):
            raise ValueError(f"commands must have shape {(b, 2, 5, 2)}, got {commands.shape}")
        finite = np.isfinite(commands)
        if finite.all():
            nonfinite = np.zeros(b, dtype=np.int64)
        else:
            nonfinite = np.sum(~finite, axis=(1, 2, 3)).astype(np.int64)
            commands = np.where(finite, commands, 0.0)
        live = ~self.finished
        if not live.all():
            commands = np.where(live[:, None, None, None], commands, 0.0)
            frozen = (self.robots.copy(), self.ball_pos.copy(), self.ball_vel.copy())
        positioning = self.situation != Situation.PLAY
        poses = self.robots.reshape(b, 10, 3)
        touch, extent = step_physics(poses, self.wheels.reshape(b, 10, 2), self.ball_pos,
                                     self.ball_vel, commands.reshape(b, 10, 2), cfg, self.geom,
                                     hold_ball=positioning)
        if not live.all():
            dead = ~live
            self.robots[dead] = frozen[0][dead]
            self.ball_pos[dead] = frozen[1][dead]
            self.ball_vel[dead] = frozen[2][dead]
            self.wheels[dead] = 0.0
            touch[dead] = False
        info = self._referee_step(live, positioning, nonfinite, touch.reshape(b, 2, 5), extent)
        self.frame += live
        return info

    def _referee_step(self, live: np.ndarray, positioning: np.ndarray, nonfinite: np.ndarray,
                      touch: np.ndarray, extent: np.ndarray) -> StepInfo:
        """The referee after the physics; `extent` (B, 10) are the robots' bounding-box half
        sizes from the physics (valid for every match that is playing)."""
        b = self.batch
        cfg = self.config
        dt = cfg.dt
        ref = self.referee
        moved = np.zeros((b, 2, 5), dtype=bool)
        # End of a positioning phase: illegal robots go to their default poses, play on.
        self.situation_time_s += np.where(live & positioning, dt, 0.0)
        resume = live & positioning & (self.situation_time_s >= cfg.placement_seconds - 1e-9)
        if resume.any():
            moved |= enforce_placement(self.robots, self.ball_pos, self.situation,
                                       self.situation_team, self.half, ref.mark_y_sign, resume,
                                       self.geom)
            self.wheels[moved] = 0.0
            self.situation[resume] = int(Situation.PLAY)
            self.situation_time_s[resume] = 0.0
            ref.restart_clocks(self.ball_pos, resume)
        playing = live & ~positioning
        goals = ref.goals(self.ball_pos, self.half) * playing[:, None]
        scored = goals[:, 0] + goals[:, 1] > 0
        self.score += goals
        foul, foul_sit, foul_team = ref.fouls(self.robots, self.ball_pos, self.half, dt,
                                              playing & ~scored, extent)
        fouled = foul != FOUL_NONE
        stale = ref.stalemate(self.ball_pos, dt, playing & ~scored & ~fouled)
        # Match clock (it runs through the positioning phases too).
        self.time_s += np.where(live, dt, 0.0)
        half_over = live & (self.time_s >= cfg.half_seconds - 1e-9)
        to_second = half_over & (self.half == 0)
        ends = half_over & (self.half == 1)
        self.finished |= ends
        self.half[to_second] = 1
        self.time_s[to_second] = 0.0
        # New situations, most important first (a goal over a foul over a stalemate).
        call = (stale | fouled | scored) & ~half_over
        if call.any():
            sit = np.where(scored, int(Situation.KICKOFF),
                           np.where(fouled, foul_sit, int(Situation.FREE_BALL)))
            conceding = np.where(goals[:, 0] > 0, 1, 0)
            ball_side = np.where(self.ball_pos[:, 0] >= 0.0, 1.0, -1.0)
            half_team = np.where(team_sign(0, self.half) * ball_side < 0, 0, 1)  # defends it
            team_for = np.where(scored, conceding, np.where(fouled, foul_team, half_team))
            ref.mark_y_sign = np.where(call & stale,
                                       np.where(self.ball_pos[:, 1] >= 0.0, 1.0, -1.0),
                                       ref.mark_y_sign)
            # (call excludes the matches at half time, so the two calls touch other rows.)
            moved |= self._call(call, sit, team_for, teleport=False)
        if to_second.any():
            # Half time: teams change ends and line up for team 1's kick-off.
            moved |= self._call(to_second, np.full(b, int(Situation.KICKOFF)),
                                np.ones(b, dtype=np.int64), teleport=True)
        if ends.any():
            self.situation[ends] = int(Situation.PLAY)
            self.ball_vel[ends] = 0.0
        return StepInfo(
            goals=goals.astype(np.int64),
            nonfinite_commands=nonfinite,
            situation_started=call | to_second,
            kicked_off=resume,
            ball_touch=touch,
            fouls=np.where(call, foul, FOUL_NONE),
            half_ended=half_over,
            robots_moved=moved,
        )

    def _call(self, matches: np.ndarray, situation: np.ndarray, team: np.ndarray,
              teleport: bool) -> np.ndarray:
        """Start a situation's positioning phase in the given matches: ball to its mark and
        held; with `teleport` every robot goes to its default pose, otherwise only the
        robots in the way of the ball. Returns the (B, 2, 5) mask of robots moved."""
        rows = np.flatnonzero(matches)
        self.situation[rows] = np.asarray(situation)[rows]
        self.situation_team[rows] = np.asarray(team)[rows]
        self.situation_time_s[rows] = 0.0
        # Placements are looked up for the matches concerned only.
        poses, mark = default_placements(self.situation[rows], self.situation_team[rows],
                                         self.half[rows], self.referee.mark_y_sign[rows],
                                         self.geom)
        self.ball_pos[rows] = mark
        self.ball_vel[rows] = 0.0
        if teleport:
            self.robots[rows] = poses
            self.wheels[rows] = 0.0
            moved = np.broadcast_to(matches[:, None, None], (self.batch, 2, 5)).copy()
        else:
            full = np.zeros_like(self.robots)
            full[rows] = poses
            moved = move_off_ball(self.robots, self.ball_pos, full, matches)
            self.wheels[moved] = 0.0
        self.referee.restart_clocks(self.ball_pos, matches)
        return moved


def _check_team(team: int) -> None:
    if team not in (0, 1):
        raise ValueError(f"team must be 0 or 1, got {team!r}")
