"""Reinforcement signals of the paper's Sect. 3.1 (Eq 27-33) and the frame tracker behind them.

Our team is team 0 of the world; everything is measured in our team frame (own goal
at -x) from the true state. `IntervalTracker.update` runs every frame;
`take_evidence` closes a decision interval. Definitions (docs/training.md):

- possession owner: the team whose robots alone touched the ball last (as sim.stats);
  a referee situation with no touch resets it to nobody;
- CT_H, CT_O: frames owned by us / them since the trial start; the possession ratio
  CTR = CT_H / CT_O is compared as the share CT_H / (CT_H + CT_O), which orders the
  same way and is defined when CT_O = 0;
- d_B2HG, d_B2OG: ball distance to our / their goal centre, mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine_c import field
from host_trainer.method.success import OWNER_NOBODY, OWNER_THEM, OWNER_US, Evidence, next_owner

OWN_GOAL = np.array([-field.HALF_LENGTH, 0.0])
OPP_GOAL = np.array([field.HALF_LENGTH, 0.0])


class IntervalTracker:
    """Per-frame bookkeeping of B matches for rewards, success and assignment."""

    def __init__(self, batch: int) -> None:
        self.batch = batch
        self.owner = np.full(batch, OWNER_NOBODY, dtype=np.int64)
        self.last_ours = np.full(batch, -1, dtype=np.int64)
        self.clean = np.zeros(batch, dtype=bool)  # no opponent touch since our last touch
        self.ct = np.zeros((batch, 2), dtype=np.int64)
        self._open()

    def _open(self) -> None:
        b = self.batch
        self.goals = np.zeros((b, 2), dtype=np.int64)
        self.touched = np.zeros((b, 5), dtype=bool)
        self.opp_touched = np.zeros((b, 5), dtype=bool)
        self.pass_from = np.zeros((b, 5), dtype=bool)
        self.diff_sum = np.zeros(b)
        self.frames = np.zeros(b, dtype=np.int64)
        self.owner_start = self.owner.copy()
        self.last_ours_start = self.last_ours.copy()
        self.share_start = self.share()

    def share(self) -> np.ndarray:
        held = self.ct.sum(axis=1)
        return np.where(held > 0, self.ct[:, 0] / np.maximum(held, 1), 0.5)

    def update(self, goals: np.ndarray, touch: np.ndarray, situation_started: np.ndarray,
               ball_team: np.ndarray, live: np.ndarray) -> None:
        """One frame: goals (B, 2) [ours, theirs], touch (B, 2, 5) [us, them], ball_team
        (B, 2) the ball in our frame, live (B,) matches still playing."""
        us, them = touch[:, 0], touch[:, 1]
        us_any, them_any = us.any(axis=1), them.any(axis=1)
        first_us = np.argmax(us, axis=1)
        # a pass: our last toucher was another field player and no opponent touched since
        received = (us_any & ~them_any & self.clean & (self.last_ours >= 1)
                    & (self.last_ours != first_us) & (first_us >= 1))
        rows = np.flatnonzero(received)
        self.pass_from[rows, self.last_ours[rows]] = True
        self.last_ours = np.where(us_any, first_us, self.last_ours)
        self.clean = np.where(them_any, False, np.where(us_any, True, self.clean))
        self.owner = next_owner(self.owner, us_any, them_any, situation_started)
        self.ct[:, 0] += (self.owner == OWNER_US) & live
        self.ct[:, 1] += (self.owner == OWNER_THEM) & live
        self.goals += goals
        self.touched |= us
        self.opp_touched |= them
        d_home = np.hypot(*(ball_team - OWN_GOAL).T)
        d_opp = np.hypot(*(ball_team - OPP_GOAL).T)
        self.diff_sum += np.where(live, d_home - d_opp, 0.0)
        self.frames += live

    def take_evidence(self, ball: np.ndarray, ball_vel: np.ndarray, ours: np.ndarray,
                      theirs: np.ndarray) -> Evidence:
        """Close the interval (state now in our frame: ball (B,2), ball_vel (B,2), ours and
        theirs (B,5,2)) and open the next one."""
        ev = Evidence(
            goals_for=self.goals[:, 0].copy(), goals_against=self.goals[:, 1].copy(),
            touched=self.touched.copy(), opponent_touched=self.opp_touched.copy(),
            pass_from=self.pass_from.copy(), owner_start=self.owner_start,
            owner_end=self.owner.copy(), last_ours_start=self.last_ours_start,
            last_ours_end=self.last_ours.copy(), ball_end=ball.copy(),
            ball_vel_end=ball_vel.copy(), ours_end=ours.copy(), theirs_end=theirs.copy(),
            possession_share_start=self.share_start, possession_share_end=self.share(),
            mean_goal_distance_diff=self.diff_sum / np.maximum(self.frames, 1))
        self._open()
        return ev


@dataclass
class RewardWeights:
    score: float = 10.0
    tau: float = 0.001
    possession_ratio: float = 3.0
    possession_change: float = 4.0
    right_action: float = 2.0


def score_reward(ev: Evidence, w: RewardWeights) -> np.ndarray:
    """Eq 27: +10 per goal of ours, -10 per goal of theirs in the interval."""
    return w.score * (ev.goals_for - ev.goals_against).astype(np.float64)


def distance_reward(ev: Evidence, w: RewardWeights) -> np.ndarray:
    """Eq 28: tau * mean(d_B2HG - d_B2OG) over the interval's frames (> 0 in their half)."""
    return w.tau * ev.mean_goal_distance_diff


def possession_ratio_reward(ev: Evidence, w: RewardWeights) -> np.ndarray:
    """Eq 29: +3 if the possession ratio rose over the interval, -3 otherwise (literal)."""
    rose = ev.possession_share_end > ev.possession_share_start
    return np.where(rose, w.possession_ratio, -w.possession_ratio)


def possession_change_reward(ev: Evidence, w: RewardWeights) -> np.ndarray:
    """Eq 30 (B, 4): +4 to the agent whose touch gained possession for us (our last toucher
    at the end), -4 to the agent who had it when it was lost to them (our last toucher at
    the start)."""
    b = ev.owner_end.shape[0]
    r = np.zeros((b, 4))
    gained = (ev.owner_start != OWNER_US) & (ev.owner_end == OWNER_US) & (ev.last_ours_end >= 1)
    lost = (ev.owner_start == OWNER_US) & (ev.owner_end == OWNER_THEM) & (ev.last_ours_start >= 1)
    rows = np.flatnonzero(gained)
    r[rows, ev.last_ours_end[rows] - 1] += w.possession_change
    rows = np.flatnonzero(lost)
    r[rows, ev.last_ours_start[rows] - 1] -= w.possession_change
    return r


def right_action_reward(success: np.ndarray, w: RewardWeights) -> np.ndarray:
    """Eq 31 (B, 4): +2 where the agent's action succeeded (host_trainer.method.success)."""
    return np.where(success, w.right_action, 0.0)


TERM_NAMES = ("eq27_score", "eq28_distance", "eq29_possession_ratio", "eq30_possession_change",
              "eq31_right_action")


def reward_terms(ev: Evidence, success: np.ndarray, w: RewardWeights) -> np.ndarray:
    """(5, B, 4) the five terms of TERM_NAMES per agent; the team terms Eq 27-29 are the
    match's (before Eq 35 splits them), repeated for each agent. `combine_terms` gives
    Eq 32 and 33 from them; the metrics sum them per term."""
    b = ev.goals_for.shape[0]
    team = [np.broadcast_to(f(ev, w)[:, None], (b, 4))
            for f in (score_reward, distance_reward, possession_ratio_reward)]
    return np.stack([*team, possession_change_reward(ev, w), right_action_reward(success, w)])


def combine_terms(terms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(r^G (B,), r^L (B, 4)) from `reward_terms`: Eq 32 r^G = r^1 + r^2 + r^3 and
    Eq 33 r^L = r^4 + r^5."""
    return terms[0, :, 0] + terms[1, :, 0] + terms[2, :, 0], terms[3] + terms[4]


def team_reward(ev: Evidence, w: RewardWeights) -> np.ndarray:
    """Eq 32: r^G = r^1 + r^2 + r^3, (B,)."""
    return combine_terms(reward_terms(ev, np.zeros((ev.goals_for.shape[0], 4), bool), w))[0]


def individual_reward(ev: Evidence, success: np.ndarray, w: RewardWeights) -> np.ndarray:
    """Eq 33: r^L = r^4 + r^5, (B, 4)."""
    return combine_terms(reward_terms(ev, success, w))[1]
