"""Credit: the open transitions of B matches x 4 agents and how a reward reaches q.

A decision of agent i in match b opens a transition. The rewards of the frames after it
(Eq 27-33, assigned by Eq 35) accumulate in it until the next decision tick of its
match, where it closes, always (docs/training.md "Credit"):

- the match is in play and decides again: Eq 17 with the value V(s') of the new state;
- a goal fell in the interval: the goal ends the episode, V(s') = 0 (the kick-off that
  follows is placed by the referee whatever was done before it);
- the match left play otherwise (foul, free ball, goal kick, half time): the transition
  ends with the reward accumulated up to that tick, bootstrapped on the state at the
  stoppage (the robots are where play stopped; the restart is placed from there).

Then Eq 18 applies the TD error to the match's own eligibility traces (fql.Traces), and
at a goal or a stoppage the match's traces are cleared: no action links the state
before a restart to the one after it. A match out of play opens nothing, and its traces
do not age while it waits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from host_trainer.method.fql import Decision, FuzzyQ, Traces, td_delta


@dataclass
class Closed:
    """The transitions that closed at one tick (for Eq 10's records and the PNN)."""

    mask: np.ndarray
    """(B, 4) True where a transition closed."""
    reward: np.ndarray
    """(B, 4) its accumulated reward r (0 elsewhere)."""
    action: np.ndarray
    """(B, 4) the action it played."""
    x: np.ndarray
    """(B, 4, 24) the joint state it was decided in."""
    tick: np.ndarray
    """(B, 4) the decision tick (within the trial) it was decided at."""


class Credit:
    """Open transitions and their traces; `reward`, `close` and `open` once per tick."""

    def __init__(self, fq: FuzzyQ, batch: int, gamma: float, lam: float, cutoff: float,
                 kind: str, batch_step: str = "mean") -> None:
        self.fq = fq
        self.gamma = float(gamma)
        self.traces = Traces(batch, fq.n_joint, gamma, lam, cutoff, kind, batch_step)
        self.pending = np.zeros((batch, 4), dtype=bool)
        self.r_acc = np.zeros((batch, 4))
        self.q_prev = np.zeros((batch, 4))  # Q(s_t, a_t) of the open decision (Eq 16)
        self.x_prev = np.zeros((batch, 4, 24))
        self.a_prev = np.zeros((batch, 4), dtype=np.int64)
        self.t_prev = np.zeros((batch, 4), dtype=np.int64)

    def reward(self, r: np.ndarray) -> None:
        """The assigned rewards (B, 4) of the frames since the last tick join the open
        transitions (a match with none open has no one to credit)."""
        self.r_acc += np.where(self.pending, r, 0.0)

    def close(self, value: np.ndarray, goal: np.ndarray, playing: np.ndarray,
              lr: float) -> Closed:
        """Close every open transition at this tick: value (B, 4) V(s') of the state now
        (Eq 1 or 2-3), goal (B,) a goal fell in the interval, playing (B,) the match is in
        play now. Eq 17, Eq 18 on the match's traces, and the traces of a match at a goal
        or a stoppage cleared."""
        closing = self.pending.copy()
        v_next = np.where(goal[:, None], 0.0, value)  # a goal ends the episode
        delta = np.where(closing, td_delta(self.r_acc, self.gamma, v_next, self.q_prev, lr),
                         0.0)
        self.traces.apply(self.fq.q, delta, lr)
        self.traces.end(np.asarray(goal) | ~np.asarray(playing))
        out = Closed(mask=closing, reward=np.where(closing, self.r_acc, 0.0),
                     action=self.a_prev.copy(), x=self.x_prev.copy(), tick=self.t_prev.copy())
        self.pending[:] = False
        self.r_acc[:] = 0.0
        return out

    def open(self, d: Decision, joint_idx: np.ndarray, decided: np.ndarray, x: np.ndarray,
             t: int) -> None:
        """The decisions of this tick (decided (B, 4)) open transitions: their Q (Eq 16)
        is kept for Eq 17 and their fired rules enter the traces (Eq 19)."""
        if not decided.any():
            return
        q_now = self.fq.q_value(d, joint_idx)
        self.traces.push(d.fired, joint_idx, decided)
        self.q_prev[:] = np.where(decided, q_now, self.q_prev)
        self.x_prev[:] = np.where(decided[..., None], x, self.x_prev)
        self.a_prev[:] = np.where(decided, d.actions, self.a_prev)
        self.t_prev[:] = np.where(decided, t, self.t_prev)
        self.pending[:] = decided
