"""`mirosot report runs/NAME --out DIR`: one directory that shows what a run learned.

DIR/ holds:
- `team.bin` - the run exported (full q values, host_trainer.tools.export);
- `eval.json` - `mirosot eval`'s JSON for these tables against every tier;
- `references.json` - the same JSON for two references played on the same seeds:
  `untrained` (the run's config at trial 0, exported as the run is) and `default` (the
  shipped team, `mirosot eval --tables default`), against `references` opponents;
- `quantize.json` - float-vs-fixed decision agreement over the team's matches;
- `fig7_*.png` .. `fig11_*.png` - the paper's Fig. 7-11 from the run's metrics;
- `replay.html` - match 0 against tier1, as the C engine played it (sim.replay_html),
  and `replay_poster.png`, one frame of it;
- `report.md` (for terminals) and `report.html` (host_trainer/tools/report_html.py: a page
  for a browser, also on a phone).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from host_trainer.evaluation.evaluate import (
    TIERS,
    play_opponents,
    resolve_opponents,
    table1_markdown,
)
from host_trainer.evaluation.plots import load_metrics, write_plots
from host_trainer.evaluation.quantize_report import agreement_report, format_report
from host_trainer.method.config import TrainConfig
from host_trainer.tools.export import atomic_write, export_state, float_policy, load_run
from host_trainer.tools.report_html import REFERENCES, report_page
from host_trainer.training.tables import tables_from_state

REPLAY_FRAMES = 6000  # frames kept in the HTML replay (a full match has 36,000)
TRAIN_LOG = "train_command.json"
"""Written into a run directory by `mirosot train`: one entry per invocation (argv, start,
seconds, trials before and after), so a report can name the command and its minutes."""



def untrained_tables(cfg: TrainConfig) -> bytes:
    """The tables of `cfg` at trial 0 (initial q, empty PNN), exported as a run is."""
    from host_trainer.training.rollout import Learner

    learner = Learner(cfg)
    data, _ = tables_from_state(cfg, learner.fq.q, learner.pnn)
    return data


def eval_json(tables: bytes, runs: dict[str, Any], matches: int, seed: int,
              seconds: float | None) -> dict[str, Any]:
    """`mirosot eval --json`'s object for played opponents (evaluate.evaluate's shape)."""
    return {"tables_sha256": hashlib.sha256(tables).hexdigest(), "matches": matches,
            "seed": seed, "seconds": seconds if seconds is not None else 600.0,
            "opponents": {name: run.metrics for name, run in runs.items()}}


def train_log(run_dir: str | Path) -> list[dict[str, Any]]:
    """The run's `train_command.json` entries ([] if it has none, e.g. an older run)."""
    p = Path(run_dir) / TRAIN_LOG
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return []
    return data if isinstance(data, list) else []


def poster_frame(recording: Any) -> int:
    """The frame the replay's poster shows: the first goal's, else the middle one."""
    scores = np.asarray(recording.score).sum(axis=1)
    goals = np.flatnonzero(scores > 0)
    return max(0, int(goals[0]) - 30) if goals.size else len(recording) // 2


def beats(metrics: dict[str, Any]) -> bool | None:
    """True if the 95 % interval of the goal difference per match lies above 0, False if
    it lies below or holds 0, None if there is no interval (fewer than 2 matches)."""
    ci = metrics.get("goal_diff_ci95")
    return None if ci is None else bool(ci[0] > 0.0)


def write_report(run_dir: str | Path, out_dir: str | Path, matches: int = 4,
                 seconds: float | None = None, seed: int = 0, references: str = "all",
                 workers: int = 0, command: str = "") -> Path:
    """Build the report directory (see the module docstring); returns report.md's path.
    `references` = the opponents the two references play ('' = none); `command` = the
    command line that made the report (shown on the page)."""
    from sim.render import render_png
    from sim.replay_html import write_replay

    run = load_run(run_dir)
    rows = load_metrics(run_dir)
    ref_opponents = resolve_opponents(references) if references else []
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tables, summary, pnn = export_state(run)  # one relabelling for the tables and the float policy
    atomic_write(out / "team.bin", tables)
    runs = play_opponents(tables, list(TIERS), matches, seed, seconds, workers, record="tier1")
    result = eval_json(tables, runs, matches, seed, seconds)
    (out / "eval.json").write_text(json.dumps(result, indent=1, sort_keys=True))
    refs: dict[str, Any] = {}
    if ref_opponents:
        for name, ref_tables in (("untrained", untrained_tables(run.config)),
                                 ("default", _default_tables())):
            played = play_opponents(ref_tables, ref_opponents, matches, seed, seconds, workers)
            refs[name] = eval_json(ref_tables, played, matches, seed, seconds)
    (out / "references.json").write_text(json.dumps(refs, indent=1, sort_keys=True))

    recording = runs["tier1"].recording
    replay = poster = None
    if recording is not None and len(recording):
        stride = max(1, len(recording) // REPLAY_FRAMES)
        title = f"{Path(run_dir).name} (C engine) vs tier1, seed {seed}"
        write_replay(recording, out / "replay.html", title=title, stride=stride)
        k = poster_frame(recording)
        render_png(out / "replay_poster.png", recording.robots[k], recording.ball[k],
                   title=f"{title}, {recording.time_s[k]:.1f} s", dpi=60)
        replay, poster = "replay.html", "replay_poster.png"
    quant = agreement_report(float_policy(run, pnn=pnn), [r.log for r in runs.values()])
    (out / "quantize.json").write_text(json.dumps(quant, indent=1, sort_keys=True))
    figures = [p.name for p in write_plots(rows, out)]

    md = [f"# Report of run `{Path(run_dir).name}`", "",
          f"Trials trained: {run.trial} of {run.config.trials}; tables sha256 "
          f"`{result['tables_sha256']}` ({summary['bytes']} bytes, "
          f"{summary['learned_rules']} of 729 rules learned, agents' q spread "
          f"{summary['agent_spread']:.3g}).", ""]
    md += _comparison_markdown(result, refs)
    md += [f"## Table 1 ({matches} matches per opponent, "
           f"{result['seconds']:g} s each, seed {seed}, C engine as on site)", "",
           table1_markdown(result),
           "Shares in %; success rates = successes / attempts in the matches "
           "(host_trainer/evaluation/attempts.py, success.py's criteria); '-' = undefined "
           "(no attempt / no prediction).", "",
           "## Quantisation", "", format_report(quant), "",
           "## Learning curves (Fig. 7-11)", ""]
    md += [f"![{name}]({name})" for name in figures]
    md += ["", "## Replay", "",
           f"[{replay}]({replay})" if replay else "(no frames recorded)", ""]
    report_md = out / "report.md"
    report_md.write_text("\n".join(md), encoding="utf-8")
    page = report_page(run_name=Path(run_dir).name, run=run, summary=summary, result=result,
                       references=refs, quant=quant, rows=rows, figures=figures,
                       replay=replay, poster=poster, train_log=train_log(run_dir),
                       command=command)
    (out / "report.html").write_text(page, encoding="utf-8")
    return report_md


def _default_tables() -> bytes:
    from host_trainer.evaluation.evaluate import resolve_tables

    return resolve_tables("default")


def gd_text(metrics: dict[str, Any]) -> str:
    """'+1.25 [+0.40, +2.10]': goal difference per match and its 95 % interval."""
    ci = metrics.get("goal_diff_ci95")
    text = f"{metrics['goal_diff_per_match']:+.2f}"
    return text + (f" [{ci[0]:+.2f}, {ci[1]:+.2f}]" if ci is not None else "")


def _comparison_markdown(result: dict[str, Any], refs: dict[str, Any]) -> list[str]:
    head = "| Opponent | this run | " + " | ".join(refs) + " |"
    lines = ["## Goal difference per match beside the references (95 % interval)", "",
             head, "|" + "---|" * (2 + len(refs))]
    for name, m in result["opponents"].items():
        cells = [gd_text(m)] + [gd_text(r["opponents"][name]) if name in r["opponents"]
                                else "-" for r in refs.values()]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines + ["", "References: " + "; ".join(f"{k} = {REFERENCES[k]}" for k in refs)
                    + "; the same seeds and matches." if refs else "(no references played)", ""]
