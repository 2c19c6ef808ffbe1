"""Measure the ordering of the scripted tiers: tier k+1 against tier k over seeded matches.

Each pairing plays `matches` matches, half with the stronger tier as team 0
and half as team 1 (so neither side's start is favoured), all matches of one
side assignment in one batch. The ordering holds for a pairing when the
stronger tier scores more goals in total than the weaker one.
"""

from __future__ import annotations

from typing import Any

import numpy as np

PAIRINGS = (("tier2", "tier1"), ("tier3", "tier2"), ("tier4", "tier3"))


def play_pairing(strong: str, weak: str, matches: int, seconds: float, seed: int) -> dict[str, Any]:
    """Goals of `strong` and `weak` over `matches` matches, sides alternated."""
    from sim.match import play_match

    if matches < 1:
        raise ValueError(f"matches must be at least 1, got {matches}")
    as_home = (matches + 1) // 2
    diffs: list[np.ndarray] = []
    strong_goals = weak_goals = 0
    for strong_side, count in ((0, as_home), (1, matches - as_home)):
        if count == 0:
            continue
        home, away = (strong, weak) if strong_side == 0 else (weak, strong)
        result = play_match(home, away, seconds=seconds, seed=seed + strong_side,
                            batch=count, record=False)
        goals_strong = result.score[:, strong_side]
        goals_weak = result.score[:, 1 - strong_side]
        strong_goals += int(goals_strong.sum())
        weak_goals += int(goals_weak.sum())
        diffs.append(goals_strong - goals_weak)
    diff = np.concatenate(diffs)
    return {
        "strong": strong,
        "weak": weak,
        "matches": matches,
        "seconds": seconds,
        "strong_goals": strong_goals,
        "weak_goals": weak_goals,
        "strong_wins": int(np.sum(diff > 0)),
        "draws": int(np.sum(diff == 0)),
        "weak_wins": int(np.sum(diff < 0)),
        "mean_goal_difference": round(float(diff.mean()), 3),
        "holds": strong_goals > weak_goals,
    }


def rank_tiers(matches: int = 20, seconds: float = 120.0, seed: int = 0) -> dict[str, Any]:
    """Every pairing of `PAIRINGS`, and whether the whole ordering holds."""
    rows = [play_pairing(s, w, matches, seconds, seed + 10 * i) for i, (s, w) in
            enumerate(PAIRINGS)]
    return {
        "matches": matches,
        "seconds": seconds,
        "seed": seed,
        "command": f"mirosot sim tiers --matches {matches} --seconds {seconds:g} --seed {seed}",
        "pairings": rows,
        "ordering_holds": all(row["holds"] for row in rows),
    }


def format_table(report: dict[str, Any]) -> str:
    """A Markdown table of `rank_tiers`' report."""
    lines = [
        f"{report['matches']} matches of {report['seconds']:g} s per pairing "
        f"(seed {report['seed']}); sides alternated",
        "",
        "| stronger | weaker | goals (stronger:weaker) | W / D / L (stronger) | mean diff "
        "| holds |",
        "|---|---|---|---|---|---|",
    ]
    for row in report["pairings"]:
        lines.append(
            f"| {row['strong']} | {row['weak']} | {row['strong_goals']}:{row['weak_goals']} | "
            f"{row['strong_wins']} / {row['draws']} / {row['weak_wins']} | "
            f"{row['mean_goal_difference']:+.2f} | {'yes' if row['holds'] else 'NO'} |"
        )
    lines.append("")
    lines.append(f"ordering holds: {'yes' if report['ordering_holds'] else 'NO'}")
    return "\n".join(lines)
