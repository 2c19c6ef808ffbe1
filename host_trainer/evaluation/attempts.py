"""Success rates of actions in full matches (the paper's Table 1): completions / attempts.

A skill *episode* of host_trainer/method/success.py (a run of decisions with one action) is the
right unit for the Eq 31 reward, but not for a match statistic: both teams switch actions
many times a second, so most episodes start with the agent far from the ball or end
before the ball arrives. Here an *attempt* starts when an agent really performs the skill
(on the ball, for shoot / pass / clear) or is the one who should (intercept), and is
followed to its outcome even if the agent's action changes afterwards, with the criteria
of host_trainer/method/success.py (on_target, crossed_mouth, cleared_away, SHOT_MIN_SPEED, ...).

Judged every frame from the true world state in our team frame (own goal at -x), robots
0..4 of ours (0 = the keeper, which has no action). An agent is a field player 1..4.
"Touch" is the simulator's StepInfo.ball_touch (a robot's square within 1 mm of the ball).
A frame in which an opponent touches the ball is an opponent touch whoever else touched.

shoot / pass / clear (one open attempt per agent):

- start: agent i touches the ball, no opponent touches it in that frame, the action i
  holds is the skill, the match is in play, and i is not already on a *spell* of that
  skill (below); a clear starts only with the ball in our half (x < 0) before the touch
  (there is nothing to clear in their half). ball_x0 = the ball's x before the touch;
- spell: the agent's own consecutive work on the ball. It begins with the attempt and
  lasts until another robot touches the ball without i (ours or theirs), an opponent
  touches it, i touches it under another action, or a referee stoppage. Touches of i
  under the same action in a spell belong to its attempt (a push of several frames is
  one shot), and a resolved attempt is not restarted until the spell ends;
- shoot succeeds on a goal for or when the ball rolls on target (success.on_target:
  toward the opponent mouth, >= SHOT_MIN_SPEED) before any other robot touches it; it
  fails on an opponent touch, a touch by another of ours (without i), i's touch under
  another action, a goal against, or the horizon;
- pass succeeds when the next touch by another robot is by another of our field
  players (without i in that frame) and no opponent touched in between; it fails on an
  opponent touch, our keeper's touch, i's touch under another action, any goal, or the
  horizon;
- clear succeeds when the ball is success.cleared_away (opponent half, or a wing beside
  our penalty area CLEAR_ADVANCE further up the field than ball_x0); it fails on an
  opponent touch, a goal against, the ball crossing our mouth (success.crossed_mouth on
  the frame's straight path, from the touch on), i's touch under another action, or the
  horizon. A teammate's touch does not end it (the ball stays ours, as in success.py);
  a goal for is a success (the ball is in their half).

intercept (one open attempt per agent):

- start: in play, our team does not hold the ball (possession owner as in
  host_trainer.method.rewards: the team whose robots alone touched it last, nobody after a
  stoppage until the next touch), agent i's action is intercept, i is our field player
  nearest the ball (centre distance), and i has no open intercept attempt. *Loose* when
  nobody held the ball at the start;
- succeeds when i touches the ball with no opponent touching it in that frame (our team
  gains possession by i's touch);
- fails on a goal against, the horizon, or, for a loose ball, an opponent touch first
  (they won it). When the opponents held the ball their further touches are expected
  and do not end it;
- discarded (not counted) when another of our robots gains possession first (a
  teammate won the ball: no outcome of i's intercept), on a goal for or another stoppage.

Every attempt: not resolved within HORIZON_S seconds -> failure. A referee stoppage
(a situation called: goal, foul, free ball, half time) resolves the open attempts: a goal
as said above; any other stoppage *discards* them (the referee took the ball before the
action had an outcome; counting them either way would credit or blame the action for the
referee). Attempts still open when the matches end are discarded too (`finish`).

Success rate of a skill = successes / attempts (resolved, not discarded), None without
an attempt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from host_trainer.method.success import (
    CLEAR,
    INTERCEPT,
    OWNER_NOBODY,
    OWNER_US,
    PASS,
    SHOOT,
    cleared_away,
    crossed_mouth,
    next_owner,
    on_target,
)

# s: an attempt without an outcome by then failed (a pass or shot crosses the field in ~1 s)
HORIZON_S = 3.0
SKILLS = {"clear": CLEAR, "intercept": INTERCEPT, "shoot": SHOOT, "pass": PASS}
BALL_SKILLS = (SHOOT, PASS, CLEAR)


@dataclass
class FrameEvidence:
    """One simulator frame of B matches, after the step, in our team frame."""

    touch: np.ndarray  # (B, 2, 5) bool robots [ours, theirs] touching the ball this frame
    goals: np.ndarray  # (B, 2) int goals [for, against] this frame
    stoppage: np.ndarray  # (B,) bool a referee situation was called this frame
    ball: np.ndarray  # (B, 2) mm after the frame
    ball_vel: np.ndarray  # (B, 2) mm/s after the frame
    ours: np.ndarray  # (B, 5, 2) mm our robots after the frame
    actions: np.ndarray  # (B, 4) int action 1..6 our field players held in the frame, 0 none
    in_play: np.ndarray  # (B,) bool the game state was play in this frame
    live: np.ndarray  # (B,) bool the match was still running


def _check(ev: FrameEvidence, b: int) -> None:
    shapes = {"touch": (b, 2, 5), "goals": (b, 2), "stoppage": (b,), "ball": (b, 2),
              "ball_vel": (b, 2), "ours": (b, 5, 2), "actions": (b, 4), "in_play": (b,),
              "live": (b,)}
    for name, shape in shapes.items():
        got = np.shape(getattr(ev, name))
        if got != shape:
            raise ValueError(f"FrameEvidence.{name} has shape {got}, expected {shape}")
    if not (np.all(np.isfinite(ev.ball)) and np.all(np.isfinite(ev.ball_vel))
            and np.all(np.isfinite(ev.ours))):
        raise ValueError("FrameEvidence positions and velocities must be finite")


class AttemptTracker:
    """Attempts of B matches, updated every frame; counts per action index 0..6."""

    def __init__(self, batch: int, fps: float = 60.0, horizon_s: float = HORIZON_S) -> None:
        if isinstance(batch, bool) or not isinstance(batch, int | np.integer) or batch < 1:
            raise ValueError(f"batch must be an integer >= 1, got {batch!r}")
        if not (np.isfinite(fps) and fps > 0 and np.isfinite(horizon_s) and horizon_s > 0):
            raise ValueError(f"fps and horizon_s must be > 0, got {fps}, {horizon_s}")
        self.batch = int(batch)
        self.horizon = max(1, int(round(horizon_s * fps)))  # frames
        shape = (self.batch, 4)
        self.kind = np.zeros(shape, dtype=np.int64)  # open shoot/pass/clear attempt, 0 none
        self.age = np.zeros(shape, dtype=np.int64)  # frames since it started
        self.x0 = np.zeros(shape)  # ball x before the touch that started it
        self.spell = np.zeros(shape, dtype=np.int64)  # skill of the agent's spell, 0 none
        self.icp = np.zeros(shape, dtype=bool)  # open intercept attempt
        self.icp_age = np.zeros(shape, dtype=np.int64)
        self.icp_loose = np.zeros(shape, dtype=bool)  # nobody held the ball at its start
        self.owner = np.full(self.batch, OWNER_NOBODY, dtype=np.int64)
        self.prev_ball: np.ndarray | None = None
        # per match and action index: resolved attempts, successes, discarded attempts
        self.match_attempts = np.zeros((self.batch, 7), dtype=np.int64)
        self.match_successes = np.zeros((self.batch, 7), dtype=np.int64)
        self.match_discarded = np.zeros((self.batch, 7), dtype=np.int64)

    # --- bookkeeping -------------------------------------------------------------------

    @property
    def attempts(self) -> np.ndarray:
        """Resolved attempts per action index 0..6, summed over the matches."""
        return self.match_attempts.sum(axis=0)

    @property
    def successes(self) -> np.ndarray:
        return self.match_successes.sum(axis=0)

    @property
    def discarded(self) -> np.ndarray:
        return self.match_discarded.sum(axis=0)

    def _ball_end(self, mask: np.ndarray, outcome: str) -> None:
        """Resolve the open shoot/pass/clear attempts in `mask` (B, 4)."""
        mask = mask & (self.kind > 0)
        if mask.any():
            self._count(np.nonzero(mask)[0], self.kind[mask], outcome)
            self.kind[mask] = 0

    def _icp_end(self, mask: np.ndarray, outcome: str) -> None:
        mask = mask & self.icp
        if mask.any():
            rows = np.nonzero(mask)[0]
            self._count(rows, np.full(rows.size, INTERCEPT), outcome)
            self.icp[mask] = False

    def _count(self, rows: np.ndarray, kinds: np.ndarray, outcome: str) -> None:
        if outcome == "discard":
            np.add.at(self.match_discarded, (rows, kinds), 1)
            return
        np.add.at(self.match_attempts, (rows, kinds), 1)
        if outcome == "success":
            np.add.at(self.match_successes, (rows, kinds), 1)

    # --- one frame ---------------------------------------------------------------------

    def update(self, ev: FrameEvidence) -> None:
        """Advance every match by one frame (see the module docstring for the rules)."""
        _check(ev, self.batch)
        touch = np.asarray(ev.touch, dtype=bool)
        us, them = touch[:, 0], touch[:, 1]
        ball = np.asarray(ev.ball, dtype=np.float64)
        prev = ball if self.prev_ball is None else self.prev_ball
        acts = np.asarray(ev.actions, dtype=np.int64)
        mine = us[:, 1:5]  # (B, 4) agent i touched
        them_any = them.any(axis=1)[:, None]
        others_ours = (us.sum(axis=1)[:, None] - mine) > 0  # another of ours touched
        others_field = (mine.sum(axis=1)[:, None] - mine) > 0  # another field player
        goals = np.asarray(ev.goals)
        g_for = (goals[:, 0] > 0)[:, None]
        g_against = (goals[:, 1] > 0)[:, None]
        halt = (np.asarray(ev.stoppage, dtype=bool) | ~np.asarray(ev.live, dtype=bool))[:, None]
        play = (np.asarray(ev.in_play, dtype=bool) & np.asarray(ev.live, dtype=bool))[:, None]
        play = play & ~halt

        # 0. intercept attempts start on the state before this frame's touches (possession)
        # and this frame's actions and positions; this frame's touches resolve them below
        ball_d = np.hypot(*(np.asarray(ev.ours, dtype=np.float64)[:, 1:5]
                            - ball[:, None, :]).transpose(2, 0, 1))
        nearest = np.arange(4)[None, :] == np.argmin(ball_d, axis=1)[:, None]
        start_icp = (play & (self.owner != OWNER_US)[:, None] & (acts == INTERCEPT) & nearest
                     & ~self.icp)
        self.icp |= start_icp
        self.icp_age[start_icp] = 0
        self.icp_loose[start_icp] = np.broadcast_to(
            (self.owner == OWNER_NOBODY)[:, None], start_icp.shape)[start_icp]

        # 1. goals and stoppages
        k = self.kind
        self._ball_end(g_against, "fail")
        self._ball_end(g_for & ((k == SHOOT) | (k == CLEAR)), "success")
        self._ball_end(g_for & (k == PASS), "fail")
        self._ball_end(halt, "discard")
        self._icp_end(g_against, "fail")
        self._icp_end(halt, "discard")

        # 2. an opponent touch fails every ball skill (and a loose-ball intercept)
        self._ball_end(them_any, "fail")
        self._icp_end(them_any & self.icp_loose, "fail")

        # 3. our touches
        k = self.kind
        handed_on = others_ours & ~mine  # another of ours touched, i did not
        self._ball_end(handed_on & (k == PASS) & others_field, "success")
        self._ball_end(handed_on & ((k == PASS) | (k == SHOOT)), "fail")  # keeper / teammate
        self._ball_end(mine & (acts != self.kind), "fail")  # i moved on to something else
        # intercept: i's clean touch wins the ball
        self._icp_end(mine & ~them_any, "success")
        self._icp_end(handed_on & ~them_any, "discard")  # a teammate won it

        # 4. spells and new shoot / pass / clear attempts
        ends = them_any | handed_on | halt | (mine & (acts != self.spell))
        self.spell[ends] = 0
        start = (play & mine & ~them_any & np.isin(acts, BALL_SKILLS) & (self.spell != acts)
                 & ((acts != CLEAR) | (prev[:, 0] < 0.0)[:, None]))
        self.spell[start] = acts[start]
        self.kind[start] = acts[start]
        self.age[start] = 0
        self.x0[start] = np.broadcast_to(prev[:, 0][:, None], start.shape)[start]

        # 5. outcomes on the ball's state
        k = self.kind
        self._ball_end((k == SHOOT) & on_target(ball, np.asarray(ev.ball_vel))[:, None],
                       "success")
        self._ball_end((k == CLEAR) & crossed_mouth(prev, ball)[:, None], "fail")
        self._ball_end((self.kind == CLEAR) & cleared_away(ball, self.x0), "success")

        # 6. the horizon
        self.age += self.kind > 0
        self.icp_age += self.icp
        self._ball_end(self.age >= self.horizon, "fail")
        self._icp_end(self.icp_age >= self.horizon, "fail")

        # possession by the same rule as host_trainer.method.rewards.IntervalTracker
        self.owner = next_owner(self.owner, us.any(axis=1), them.any(axis=1), halt[:, 0])
        self.prev_ball = ball.copy()

    def finish(self) -> None:
        """The matches ended: attempts still open have no outcome and are discarded."""
        every = np.ones((self.batch, 4), dtype=bool)
        self._ball_end(every, "discard")
        self._icp_end(every, "discard")

    def rates(self) -> dict[str, float | None]:
        """Success rate per skill name (fraction 0-1), None without a resolved attempt."""
        return {name: (float(self.successes[a] / self.attempts[a]) if self.attempts[a] else None)
                for name, a in SKILLS.items()}

    def counts(self, which: str = "attempts") -> dict[str, int]:
        """Resolved attempts ('attempts'), 'successes' or 'discarded' per skill name."""
        arr = {"attempts": self.attempts, "successes": self.successes,
               "discarded": self.discarded}[which]
        return {name: int(arr[a]) for name, a in SKILLS.items()}
