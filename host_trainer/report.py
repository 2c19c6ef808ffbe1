"""`mirosot report runs/NAME --out DIR`: one directory that shows what a run learned.

DIR/ holds:
- `team.bin` - the run exported (full q values, host_trainer.export);
- `eval.json` - `mirosot eval`'s JSON for these tables against every tier;
- `quantize.json` - float-vs-fixed decision agreement over those matches;
- `fig7_*.png` .. `fig11_*.png` - the paper's Fig. 7-11 from the run's metrics;
- `replay.html` - match 0 against tier1, as the C engine played it (sim.replay_html);
- `report.md` and `report.html` - Table 1 for this run, the figures, the links.
"""

from __future__ import annotations

import hashlib
import html
import json
from pathlib import Path
from typing import Any

from host_trainer.evaluate import TIERS, play_evaluation, table1_markdown
from host_trainer.export import atomic_write, export_state, load_run
from host_trainer.float_policy import FloatPolicy
from host_trainer.plots import load_metrics, write_plots
from host_trainer.quantize_report import agreement_report, format_report

REPLAY_FRAMES = 6000  # frames kept in the HTML replay (a full match has 36,000)


def write_report(run_dir: str | Path, out_dir: str | Path, matches: int = 4,
                 seconds: float | None = None, seed: int = 0) -> Path:
    """Build the report directory (see the module docstring); returns report.md's path."""
    from sim.replay_html import write_replay

    run = load_run(run_dir)
    rows = load_metrics(run_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tables, summary, pnn = export_state(run)  # one relabelling for the tables and the float policy
    atomic_write(out / "team.bin", tables)
    result: dict[str, Any] = {"tables_sha256": hashlib.sha256(tables).hexdigest(),
                              "matches": matches, "seed": seed,
                              "seconds": seconds if seconds is not None else 600.0,
                              "opponents": {}}
    logs = []
    replay_name = None
    for tier in TIERS:
        played = play_evaluation(tables, tier, matches, seed, seconds, record=tier == "tier1")
        result["opponents"][tier] = played.metrics
        logs.append(played.log)
        if played.recording is not None and len(played.recording):
            stride = max(1, len(played.recording) // REPLAY_FRAMES)
            write_replay(played.recording, out / "replay.html",
                         title=f"{Path(run_dir).name} (C engine) vs {tier}, seed {seed}",
                         stride=stride)
            replay_name = "replay.html"
    (out / "eval.json").write_text(json.dumps(result, indent=1, sort_keys=True))
    quant = agreement_report(FloatPolicy.from_state(run, pnn), logs)
    (out / "quantize.json").write_text(json.dumps(quant, indent=1, sort_keys=True))
    figures = [p.name for p in write_plots(rows, out)]

    md = [f"# Report of run `{Path(run_dir).name}`", "",
          f"Trials trained: {run.trial} of {run.config.trials}; tables sha256 "
          f"`{result['tables_sha256']}` ({summary['bytes']} bytes, "
          f"{summary['learned_rules']} of 729 rules learned, agents' q spread "
          f"{summary['agent_spread']:.3g}).", "",
          f"## Table 1 ({matches} matches per opponent, "
          f"{result['seconds']:g} s each, seed {seed}, C engine as on site)", "",
          table1_markdown(result),
          "Shares in %; success rates = successes / attempts in the matches "
          "(host_trainer/attempts.py, success.py's criteria); '-' = undefined "
          "(no attempt / no prediction).", "",
          "## Quantisation", "", format_report(quant), "",
          "## Learning curves (Fig. 7-11)", ""]
    md += [f"![{name}]({name})" for name in figures]
    md += ["", "## Replay", "",
           f"[{replay_name}]({replay_name})" if replay_name else "(no frames recorded)", ""]
    report_md = out / "report.md"
    report_md.write_text("\n".join(md), encoding="utf-8")
    (out / "report.html").write_text(_html(md, figures, replay_name), encoding="utf-8")
    return report_md


def _html(md: list[str], figures: list[str], replay: str | None) -> str:
    """A plain page: the Markdown lines (tables as <pre>), the figures inline."""
    body = []
    for line in md:
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("!["):
            continue
        elif line.startswith("|") or "\n|" in line:
            body.append(f"<pre>{html.escape(line)}</pre>")
        elif line.startswith("[") and replay:
            body.append(f'<p><a href="{html.escape(replay)}">{html.escape(replay)}</a></p>')
        elif line:
            body.append(f"<p>{html.escape(line)}</p>")
    body += [f'<p><img src="{html.escape(f)}" alt="{html.escape(f)}"></p>' for f in figures]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<title>MiroSot run report</title></head><body>\n" + "\n".join(body)
            + "\n</body></html>\n")
