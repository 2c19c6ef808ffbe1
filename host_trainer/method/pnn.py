"""The shared PNN action-prediction element (Specht 1990; the paper's Sect. 2.2, Eq 4-10).

Joint state (24,) of agent i, as the engine's `pnn_joint_state`: s of agent i first,
then s of the other three agents in robot order. The PNN predicts the action agent i
selects. Arithmetic in float; layout and formulas are those of engine_c/golden/pnn.py
(squared distance in Eq 4, the class mean of Eq 7 without the constant factor, which
cancels in the normalisation of Eq 8).

Sample management (documented choices, docs/training.md):
- a decision whose agent reward reaches the threshold is stored in its action's class;
- a full class replaces its oldest sample (FIFO): the policy keeps changing, so the
  oldest sample is the one most likely to describe an outdated choice;
- `relabel` moves every stored sample whose state Q now prefers another action for to
  that class (same replacement rule there);
- priors h_K (Eq 9) from the frequency of every selected action in learning;
- losses l_K (Eq 10) from a running mean of the rewards following action K, clamped to
  [loss_min, loss_max] (TrainConfig.pnn_loss_min/max).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from host_trainer.method.config import TrainConfig

N_ACTIONS = 6
N_AGENTS = 4
N_INPUTS = 6
DIM = N_AGENTS * N_INPUTS
LOSS_MIN, LOSS_MAX = 1e-3, 1024.0  # the engine's table refuses losses above 2^26 Q16 = 1024
COUNT_MAX = 1 << 24  # the engine's class-count limit


def joint_states(s_all: np.ndarray) -> np.ndarray:
    """s_all (B, 4, 6) -> (B, 4, 24): row i is agent i's joint state (own state first)."""
    out = np.empty((*s_all.shape[:-2], N_AGENTS, DIM))
    for i in range(N_AGENTS):
        order = [i] + [p for p in range(N_AGENTS) if p != i]
        out[..., i, :] = s_all[..., order, :].reshape(*s_all.shape[:-2], DIM)
    return out


def states_from_joint(x: np.ndarray, agent: np.ndarray) -> np.ndarray:
    """Inverse of `joint_states` for one row each: x (N, 24), agent (N,) -> s_all (N, 4, 6)."""
    n = x.shape[0]
    blocks = x.reshape(n, N_AGENTS, N_INPUTS)
    out = np.empty_like(blocks)
    for i in range(N_AGENTS):
        sel = agent == i
        order = [i] + [p for p in range(N_AGENTS) if p != i]
        tmp = np.empty((int(sel.sum()), N_AGENTS, N_INPUTS))
        tmp[:, order] = blocks[sel]
        out[sel] = tmp
    return out


def loss_from_reward(r: np.ndarray, lambda1: float, lambda2: float,
                     low: float = LOSS_MIN, high: float = LOSS_MAX) -> np.ndarray:
    """Eq 10: l = lambda1 r for r > 0, lambda2 / |r| for r < 0; r = 0 gives the neutral 1.
    Clamped to [low, high], at most the engine's range [1e-3, 1024] (no class can vanish):
    near r = 0 Eq 10 runs to 0 from above and to infinity from below."""
    r = np.asarray(r, dtype=np.float64)
    safe = np.where(r == 0.0, 1.0, np.abs(r))
    loss = np.where(r > 0, lambda1 * r, np.where(r < 0, lambda2 / safe, 1.0))
    return np.clip(loss, max(low, LOSS_MIN), min(high, LOSS_MAX))


class PNN:
    """Stored samples per class, class frequencies, class rewards and accuracy counters."""

    def __init__(self, sigma: float = 0.3, max_per_class: int = 64, lambda1: float = 1.0,
                 lambda2: float = 1.0, loss_rate: float = 0.05, loss_min: float = LOSS_MIN,
                 loss_max: float = LOSS_MAX) -> None:
        if not sigma > 0:
            raise ValueError(f"PNN sigma must be > 0, got {sigma}")
        if not LOSS_MIN <= loss_min <= loss_max <= LOSS_MAX:
            raise ValueError(f"PNN loss bounds must satisfy {LOSS_MIN} <= min <= max <= "
                             f"{LOSS_MAX}, got [{loss_min}, {loss_max}]")
        self.loss_min, self.loss_max = float(loss_min), float(loss_max)
        if not 1 <= max_per_class <= 64:
            raise ValueError(f"max_per_class must be 1..64, got {max_per_class}")
        self.sigma = float(sigma)
        self.max_per_class = int(max_per_class)
        self.lambda1, self.lambda2 = float(lambda1), float(lambda2)
        self.loss_rate = float(loss_rate)
        m = self.max_per_class
        self.samples = np.zeros((N_ACTIONS, m, DIM))
        self.sample_agent = np.zeros((N_ACTIONS, m), dtype=np.int64)
        self.serial = np.zeros((N_ACTIONS, m), dtype=np.int64)  # insertion order (FIFO)
        self.n = np.zeros(N_ACTIONS, dtype=np.int64)
        self.next_serial = 0
        self.class_count = np.zeros(N_ACTIONS, dtype=np.int64)  # v_K of Eq 9
        self.reward_mean = np.zeros(N_ACTIONS)
        self.reward_seen = np.zeros(N_ACTIONS, dtype=bool)
        self.correct = 0
        self.predicted = 0

    @classmethod
    def from_config(cls, cfg: TrainConfig) -> PNN:
        """The empty PNN of a training config (its pnn_* fields)."""
        return cls(cfg.pnn_sigma, cfg.pnn_max_per_class, cfg.pnn_lambda1, cfg.pnn_lambda2,
                   cfg.pnn_loss_rate, cfg.pnn_loss_min, cfg.pnn_loss_max)

    # --- inference ----------------------------------------------------------------

    def densities(self, x: np.ndarray, shift_classes: np.ndarray | None = None) -> np.ndarray:
        """Eq 4, 5, 7: x (N, 24) -> f_K (N, 6), the class means of exp(-|x-w|^2 / 2 sigma^2).

        With `shift_classes` (a (6,) mask) every row's squared distances are taken
        relative to its nearest sample of those classes, i.e. f_K times the common
        factor exp(+d2_min / 2 sigma^2): no underflow, and the factor cancels in Eq 8
        (the engine's pattern layer, docs/fixed-point.md)."""
        xs = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)  # the engine's unit clamp
        f = np.zeros((xs.shape[0], N_ACTIONS))
        d2 = {}
        for k in range(N_ACTIONS):
            nk = int(self.n[k])
            if nk == 0:
                continue
            w = np.clip(self.samples[k, :nk], 0.0, 1.0)
            d2[k] = ((xs[:, None, :] - w[None, :, :]) ** 2).sum(axis=-1)  # y_j = d^T d
        shift = np.zeros(xs.shape[0])
        used = [k for k in d2 if shift_classes is not None and shift_classes[k]]
        if used:
            shift = np.min([d2[k].min(axis=1) for k in used], axis=0)
        for k, dk in d2.items():
            g = np.exp(-(dk - shift[:, None]) / (2.0 * self.sigma**2))  # Eq 4
            f[:, k] = g.sum(axis=1) / dk.shape[1]  # Eq 5, Eq 7 (constant factor cancels in Eq 8)
        return f

    def priors(self) -> np.ndarray:
        """Eq 9: h_K = v_K / v (zeros before any action was counted)."""
        v = self.class_count.sum()
        return self.class_count / v if v > 0 else np.zeros(N_ACTIONS)

    def losses(self) -> np.ndarray:
        """Eq 10 from each class's running mean reward (1 before a class saw any reward)."""
        loss = loss_from_reward(self.reward_mean, self.lambda1, self.lambda2,
                                self.loss_min, self.loss_max)
        return np.where(self.reward_seen, loss, 1.0)

    def posteriors(self, x: np.ndarray) -> np.ndarray:
        """Eq 8: P(a^K | s) = h_K l_K f_K / sum (N, 6); all zero -> the priors, or uniform."""
        h = self.priors()
        hl = h * self.losses()
        p = hl * self.densities(x, shift_classes=hl > 0)  # shifted: the factor cancels below
        total = p.sum(axis=1, keepdims=True)
        fallback = h if h.sum() > 0 else np.full(N_ACTIONS, 1.0 / N_ACTIONS)
        return np.where(total > 0, p / np.where(total > 0, total, 1.0), fallback)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Most probable action numbers 1..6 (first on ties, as the engine)."""
        return np.argmax(self.posteriors(x), axis=1) + 1

    # --- learning -----------------------------------------------------------------

    def count_actions(self, actions: np.ndarray) -> None:
        """Eq 9's frequencies: every selected action (numbers 1..6; others ignored)."""
        a = np.asarray(actions).reshape(-1)
        a = a[(a >= 1) & (a <= N_ACTIONS)]
        self.class_count += np.bincount(a - 1, minlength=N_ACTIONS)
        while self.class_count.sum() > COUNT_MAX:  # keep the ratios inside the table's range
            self.class_count //= 2

    def record_rewards(self, actions: np.ndarray, rewards: np.ndarray) -> None:
        """Running mean of the reward of each class (feeds Eq 10)."""
        a = np.asarray(actions).reshape(-1)
        r = np.asarray(rewards, dtype=np.float64).reshape(-1)
        for k in range(N_ACTIONS):
            sel = a == k + 1
            if not sel.any():
                continue
            mean = float(r[sel].mean())
            if self.reward_seen[k]:
                self.reward_mean[k] += self.loss_rate * (mean - self.reward_mean[k])
            else:
                self.reward_mean[k] = mean
                self.reward_seen[k] = True

    def _insert(self, k: int, x: np.ndarray, agent: int) -> None:
        if self.n[k] < self.max_per_class:
            slot = int(self.n[k])
            self.n[k] += 1
        else:
            slot = int(np.argmin(self.serial[k]))  # FIFO: the oldest sample goes
        self.samples[k, slot] = x
        self.sample_agent[k, slot] = agent
        self.serial[k, slot] = self.next_serial
        self.next_serial += 1

    def _remove(self, k: int, slot: int) -> None:
        last = int(self.n[k]) - 1
        if slot != last:  # keep [0, n) contiguous
            self.samples[k, slot] = self.samples[k, last]
            self.sample_agent[k, slot] = self.sample_agent[k, last]
            self.serial[k, slot] = self.serial[k, last]
        self.n[k] = last

    def add(self, x: np.ndarray, actions: np.ndarray, agents: np.ndarray, rewards: np.ndarray,
            threshold: float) -> int:
        """Store the samples (x (N,24), action 1..6, agent 0..3) whose reward >= threshold.
        Returns how many were stored."""
        keep = (np.asarray(rewards) >= threshold) & (actions >= 1) & (actions <= N_ACTIONS)
        for row in np.flatnonzero(keep):
            self._insert(int(actions[row]) - 1, np.asarray(x[row], dtype=np.float64),
                         int(agents[row]))
        return int(keep.sum())

    def relabel(self, preferred: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> int:
        """Move each stored sample to the class of `preferred(x (N,24), agent (N,))` (1..6)
        when that differs from its class; returns the number moved."""
        rows = [(k, j) for k in range(N_ACTIONS) for j in range(int(self.n[k]))]
        if not rows:
            return 0
        ks = np.array([r[0] for r in rows])
        js = np.array([r[1] for r in rows])
        x = self.samples[ks, js].copy()
        agents = self.sample_agent[ks, js].copy()
        serials = self.serial[ks, js].copy()
        best = np.asarray(preferred(x, agents))
        moving = np.flatnonzero(best != ks + 1)
        # remove from the back of each class first so slot numbers stay valid
        for r in sorted(moving, key=lambda i: (ks[i], -js[i])):
            self._remove(int(ks[r]), int(js[r]))
        for r in sorted(moving, key=lambda i: serials[i]):  # keep their age order
            self._insert(int(best[r]) - 1, x[r], int(agents[r]))
        return int(moving.size)

    def relabel_until_settled(self, preferred: Callable[[np.ndarray, np.ndarray], np.ndarray],
                              rounds: int = 5) -> tuple[int, bool]:
        """`relabel` repeated until a round moves nothing (at most `rounds`: `preferred` may
        read this PNN's posteriors, which every move changes). Returns (samples moved,
        whether the last round moved none)."""
        moved = 0
        for _ in range(rounds):
            step = self.relabel(preferred)
            moved += step
            if step == 0:
                return moved, True
        return moved, False

    def track(self, predicted: np.ndarray, actual: np.ndarray) -> None:
        """Accuracy counters: predictions vs the actions the agents then selected."""
        p, a = np.asarray(predicted).reshape(-1), np.asarray(actual).reshape(-1)
        valid = (a >= 1) & (a <= N_ACTIONS)
        self.correct += int((p[valid] == a[valid]).sum())
        self.predicted += int(valid.sum())

    def take_accuracy(self) -> float:
        """Accuracy since the last call (nan if nothing was predicted); resets the counters."""
        acc = self.correct / self.predicted if self.predicted else float("nan")
        self.correct = self.predicted = 0
        return acc

    def stored(self) -> list[np.ndarray]:
        """Six (n_K, 24) arrays: the pattern layer, ready for the table export."""
        return [self.samples[k, : int(self.n[k])].copy() for k in range(N_ACTIONS)]

    # --- state --------------------------------------------------------------------

    def state_arrays(self) -> dict[str, Any]:
        return {"pnn_samples": self.samples, "pnn_sample_agent": self.sample_agent,
                "pnn_serial": self.serial, "pnn_n": self.n,
                "pnn_class_count": self.class_count, "pnn_reward_mean": self.reward_mean,
                "pnn_reward_seen": self.reward_seen,
                "pnn_counters": np.array([self.next_serial, self.correct, self.predicted])}

    def load_arrays(self, a: dict[str, np.ndarray]) -> None:
        if a["pnn_samples"].shape != self.samples.shape:
            raise ValueError(f"checkpoint PNN samples have shape {a['pnn_samples'].shape}, "
                             f"this config expects {self.samples.shape}")
        self.samples = a["pnn_samples"].astype(np.float64).copy()
        self.sample_agent = a["pnn_sample_agent"].astype(np.int64).copy()
        self.serial = a["pnn_serial"].astype(np.int64).copy()
        self.n = a["pnn_n"].astype(np.int64).copy()
        self.class_count = a["pnn_class_count"].astype(np.int64).copy()
        self.reward_mean = a["pnn_reward_mean"].astype(np.float64).copy()
        self.reward_seen = a["pnn_reward_seen"].astype(bool).copy()
        self.next_serial, self.correct, self.predicted = (int(v) for v in a["pnn_counters"])
