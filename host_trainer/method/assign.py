"""Reward assignment (the paper's Sect. 3.3, Eq 35): the team reward split over the agents."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class AssignWeights:
    """Factors of delta_k = w_r + w_a + w_p (role, action success, possession)."""

    role_active: float = 2.0
    role_helper: float = 1.0
    action_success: float = 1.0
    action_fail: float = 0.0
    possession: float = 1.0
    no_possession: float = 0.0


def active_player(ball: np.ndarray, ours: np.ndarray) -> np.ndarray:
    """(B,) agent 0..3 whose robot (1..4) is nearest the ball: the active player."""
    d = np.hypot(*(ours[:, 1:5] - ball[:, None, :]).transpose(2, 0, 1))
    return np.argmin(d, axis=1)


def assignment_factors(active: np.ndarray, success: np.ndarray, holds: np.ndarray,
                       w: AssignWeights) -> np.ndarray:
    """delta_k (B, 4): active (B,) agent index, success (B, 4), holds (B, 4) bools."""
    is_active = np.arange(4)[None, :] == active[:, None]
    return (np.where(is_active, w.role_active, w.role_helper)
            + np.where(success, w.action_success, w.action_fail)
            + np.where(holds, w.possession, w.no_possession))


def assign_rewards(team: np.ndarray, individual: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Eq 35: r_k = delta_k r^G / sum_i delta_i + r^L_k; team (B,), individual, delta (B, 4)."""
    total = delta.sum(axis=1, keepdims=True)
    if np.any(total <= 0):
        raise ValueError("sum of the assignment factors delta must be > 0 (Eq 35)")
    return delta * team[:, None] / total + individual
