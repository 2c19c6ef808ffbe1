"""Curriculum of opponents: a weak tier first, the next tier when the team is ready.

Rule (docs/training.md): after each evaluation period, the team is promoted to the
next tier of `curriculum` when the period's win rate (matches won / matches played,
draws are not wins) reached `promote_win_rate` and at least `promote_min_trials` trials
were played at the current tier. Independently, the last `final_tier_fraction` of the
run always plays the last tier ("a strong one at the end"). There is no demotion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Curriculum:
    tiers: list[str]
    promote_win_rate: float
    promote_min_trials: int
    final_tier_fraction: float
    total_trials: int
    level: int = 0
    trials_at_level: int = 0

    def opponent(self, trial: int) -> str:
        """The tier that trial number `trial` (0-based) plays."""
        final_start = self.total_trials - math.ceil(self.final_tier_fraction * self.total_trials)
        if trial >= final_start:
            return self.tiers[-1]
        return self.tiers[self.level]

    def trial_done(self) -> None:
        self.trials_at_level += 1

    def evaluate(self, win_rate: float) -> bool:
        """Apply the promotion rule after an evaluation period; True if promoted."""
        if (self.level + 1 < len(self.tiers) and win_rate >= self.promote_win_rate
                and self.trials_at_level >= self.promote_min_trials):
            self.level += 1
            self.trials_at_level = 0
            return True
        return False

    def state(self) -> dict[str, int]:
        return {"level": self.level, "trials_at_level": self.trials_at_level}

    def load_state(self, state: dict[str, int]) -> None:
        level = int(state["level"])
        if not 0 <= level < len(self.tiers):
            raise ValueError(f"curriculum level {level} outside the {len(self.tiers)} tiers")
        self.level, self.trials_at_level = level, int(state["trials_at_level"])
