"""PNG plots of the paper's Fig. 7-11 from a run's metrics (one point per evaluation period).

Fig. 7 prediction accuracy, Fig. 8 score difference (goal difference per match),
Fig. 9 possession share, Fig. 10 share of time with the ball in the opponent half,
Fig. 11 success rates of clear / intercept / shoot / pass. The x axis is the trial
count at the end of each evaluation period; the tier trained against is marked.
Undefined values (null in metrics.json) are gaps. A run with the paper's evaluation
games (TrainConfig.eval_games) is plotted from those games' `eval_*` numbers, as the
paper's figures are; a run without them from its training play.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

FIGURES: dict[str, tuple[str, list[str], str]] = {
    "fig7_prediction_accuracy.png": ("Fig. 7  Correct rate of action prediction",
                                     ["prediction_accuracy"], "share"),
    "fig8_score_difference.png": ("Fig. 8  Score difference of the two teams",
                                  ["goal_diff_per_match"], "goals per match"),
    "fig9_possession.png": ("Fig. 9  Ball possession of our team", ["possession"], "share"),
    "fig10_ball_in_opponent_half.png": ("Fig. 10  Ball in the opponent half",
                                        ["ball_in_opponent_half"], "share of time"),
    "fig11_success_rates.png": ("Fig. 11  Success rates of the selected actions",
                                ["success_clear", "success_intercept", "success_shoot",
                                 "success_pass"], "share"),
}


def load_metrics(run_dir: str | Path) -> list[dict[str, Any]]:
    """Rows of metrics.json (or metrics.csv); ValueError if the run has none."""
    d = Path(run_dir)
    js, cs = d / "metrics.json", d / "metrics.csv"
    if js.is_file():
        rows = json.loads(js.read_text(encoding="utf-8"))
    elif cs.is_file():
        with open(cs, newline="", encoding="utf-8") as fh:
            rows = [{k: _number(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    else:
        raise ValueError(f"{d} has no metrics.json or metrics.csv (train it first)")
    if not isinstance(rows, list) or not rows:
        raise ValueError(f"{d}: the metrics hold no evaluation period yet")
    return rows


def _number(text: str) -> Any:
    try:
        v = float(text)
    except ValueError:
        return text
    return None if math.isnan(v) else v


def _value(row: dict[str, Any], key: str) -> float:
    v = row.get(key)
    return float("nan") if v is None or isinstance(v, str) else float(v)


def from_games(rows: list[dict[str, Any]]) -> bool:
    """Whether the run played the paper's evaluation games (then the figures use them)."""
    return any(r.get("eval_games") for r in rows)


def plotted_key(rows: list[dict[str, Any]], key: str) -> str:
    """The metrics key a figure draws for `key`: its evaluation-game twin when there is one."""
    return f"eval_{key}" if from_games(rows) else key


def write_plots(rows: list[dict[str, Any]], out_dir: str | Path) -> list[Path]:
    """Write the five PNGs into out_dir; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    x = [_value(r, "trial") for r in rows]
    tiers = [str(r.get("tier", "")) for r in rows]
    source = (f"evaluation games ({rows[-1]['eval_games']} x {rows[-1]['eval_game_seconds']:g} s)"
              if from_games(rows) else "training play")
    paths = []
    for name, (title, keys, ylabel) in FIGURES.items():
        fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
        for key in keys:
            ax.plot(x, [_value(r, plotted_key(rows, key)) for r in rows], marker="o",
                    label=key.removeprefix("success_"))
        for i in range(1, len(rows)):  # where the curriculum moved on
            if tiers[i] != tiers[i - 1]:
                ax.axvline(x[i - 1], color="grey", linestyle=":", linewidth=1)
        ax.set_title(f"{title}\n({source})", fontsize=10)
        ax.set_xlabel(f"trials (tiers: {' > '.join(dict.fromkeys(tiers))})")
        ax.set_ylabel(ylabel)
        if ylabel.startswith("share"):
            ax.set_ylim(0.0, 1.0)
        else:
            ax.axhline(0.0, color="black", linewidth=0.8)
        if len(keys) > 1:
            ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = out / name
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths
