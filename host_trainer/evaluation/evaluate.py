"""Evaluation matches: our team run by the C engine exactly as on site, against the tiers.

`mirosot eval --tables team.bin|default|expert --opponent tier1|..|tier4|expert|tables:PATH|all
--matches N --seed S [--seconds SECS] [--json]`

`--tables default` is the shipped team (engine_c/data/default.bin), `--tables expert` the
expert rule base alone (what the shipped team's learned rules change).

Opponents: the scripted tiers (`all` = the four), `expert` (the expert rule base,
engine_c/data/expert.rules, run by the C engine: sim.engine_team.expert_tables)
and `tables:PATH` (the C engine on any table file), the engine teams playing the away
side from their own vision view, exactly as our team plays the home side. A
comma-separated list plays several (`--opponent tier4,expert`).

For each opponent the N matches are one batch of the simulator (one `engine_c.Engine`
per match, `sim.engine_team.EngineTeam`), full matches (2 x 5 min) unless
`--seconds` is given, the default noisy vision model, seeds from
`sim.match.derive_seeds(S)` (the same for every opponent: common random numbers).

Metrics (shares are fractions 0-1; docs/training.md "Export and evaluation"):

- goals_for, goals_against: totals over the N matches; goal_diff_per_match, win_rate
  (a draw is not a win);
- possession: our frames of possession / frames either team held (sim.stats), summed
  over the matches; ball_in_opponent_half: frames with the ball in the half we attack /
  frames played;
- prediction_accuracy: at every engine decision, for every field player with a
  decision, the engine's PNN prediction of that player's action (argmax of the
  posteriors the engine computed for it, engine_t.posteriors) against the action the
  player then took at that decision (and holds until the next one). A table whose
  engine runs no PNN (compact, or m = 0) is predicted with the float PNN of its stored
  samples on the engine's state variables; a table without any PNN sample gives null;
- success: clear, intercept, shoot, pass rates as completions / attempts
  (host_trainer.evaluation.attempts, with host_trainer.method.success's criteria), judged
  every frame from the true state on the actions our engines hold: an attempt starts when an agent
  touches the ball under that skill (intercept: the field player nearest the ball,
  while we do not hold it) and is followed to its outcome within
  host_trainer.evaluation.attempts.HORIZON_S even if the action changes. null without an attempt.
  `attempts` (resolved attempts, the denominator) and `attempts_discarded` (ended by a
  stoppage other than a goal, or by the end of the matches) per skill go alongside.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from host_trainer.evaluation.match_pool import OpponentNumbers, mean_ci95, merge, plan, play_plan
from sim.engine_team import TABLES_PREFIX, DecisionLog, decided_pairs, expert_tables

TIERS = ("tier1", "tier2", "tier3", "tier4")
SUCCESS_ACTIONS = {"clear": 5, "intercept": 4, "shoot": 1, "pass": 3}  # = attempts.SKILLS
PAPER_TABLE1 = {  # the paper's Table 1 (real robots), %: prediction, clear, intercept, shoot, pass
    "Opponent 1": (86.3, 75.6, 72.2, 66.5, 56.4),
    "Opponent 2": (90.1, 77.1, 73.1, 65.9, 56.9),
    "Opponent 3": (84.6, 71.9, 70.6, 62.3, 58.7),
    "Opponent 4": (85.2, 74.4, 70.2, 64.3, 59.2),
}


def resolve_tables(spec: str | Path | bytes) -> bytes:
    """'default' -> the packaged tables (the shipped team); 'expert' -> the expert rule
    base alone (engine_team.expert_tables); a path -> its bytes (checked by the engine)."""
    import engine_c

    if isinstance(spec, bytes):
        data = spec
    elif str(spec) == "default":
        data = engine_c.default_tables()
    elif str(spec) == "expert":
        data = expert_tables()
    else:
        p = Path(spec)
        if not p.is_file():
            raise ValueError(f"table file {p} does not exist (or pass --tables default or "
                             "--tables expert)")
        data = p.read_bytes()
    engine_c.Engine(data)  # TableError with the loader's reason if refused
    return data


def resolve_opponents(spec: str) -> list[str]:
    """A comma-separated list of tier1..tier4, 'all' (the four tiers), 'expert' (the
    expert rule base on the C engine) and 'tables:PATH' (the C engine on a table file);
    each opponent once, in the order first named."""
    names: list[str] = []
    for item in (s.strip() for s in spec.split(",")):
        for n in (TIERS if item == "all" else (item,) if item else ()):
            if n not in names:
                names.append(n)
    bad = [n for n in names if n not in (*TIERS, "expert") and not n.startswith(TABLES_PREFIX)]
    if not names or bad:
        raise ValueError(f"unknown opponent {spec!r}; use one of {TIERS}, 'expert', "
                         f"'{TABLES_PREFIX}PATH' or 'all'")
    for n in names:
        if n.startswith(TABLES_PREFIX):
            path = Path(n[len(TABLES_PREFIX):])
            if not path.is_file():
                raise ValueError(f"opponent table file {path} does not exist")
            import engine_c

            engine_c.Engine(path.read_bytes())  # TableError with the loader's reason
    return names


@dataclass
class OpponentRun:
    """One opponent's batch: its metrics, the engines' decisions and match 0's recording."""

    metrics: dict[str, Any]
    log: DecisionLog
    recording: Any = None


def _check_run(matches: int, seconds: float | None) -> float:
    from sim.config import SimConfig

    if isinstance(matches, bool) or not isinstance(matches, int) or not 1 <= matches <= 4096:
        raise ValueError(f"matches must be an integer 1..4096, got {matches!r}")
    full = 2.0 * SimConfig().half_seconds
    if seconds is None:
        seconds = full
    if not (np.isfinite(seconds) and 0 < seconds <= full):
        raise ValueError(f"seconds must be in (0, {full:g}], got {seconds}")
    return float(seconds)


def opponent_metrics(tables: bytes, n: OpponentNumbers) -> dict[str, Any]:
    """The JSON metrics of one opponent (module docstring) from its matches' numbers."""
    from host_trainer.evaluation.attempts import SKILLS

    score = n.score
    b = score.shape[0]
    diff = score[:, 0] - score[:, 1]
    held = int(n.possession_frames.sum())
    att, suc, dis = n.attempts["attempts"], n.attempts["successes"], n.attempts["discarded"]
    return {
        "goals_for": int(score[:, 0].sum()), "goals_against": int(score[:, 1].sum()),
        "goal_diff_per_match": float(diff.sum() / b),
        "goal_diff_ci95": mean_ci95(diff),
        "win_rate": float((score[:, 0] > score[:, 1]).sum() / b),
        "possession": float(n.possession_frames[:, 0].sum() / held) if held else 0.5,
        "ball_in_opponent_half": float(n.attack_half_frames.sum()
                                       / max(int(n.frames.sum()), 1)),
        "prediction_accuracy": prediction_accuracy(tables, n.log),
        "success": {name: (float(suc[a] / att[a]) if att[a] else None)
                    for name, a in SKILLS.items()},
        "attempts": {name: int(att[a]) for name, a in SKILLS.items()},
        "attempts_discarded": {name: int(dis[a]) for name, a in SKILLS.items()},
        "decisions": len(n.log),
    }


def play_evaluation(tables: bytes, opponent: str, matches: int, seed: int,
                    seconds: float | None = None, record: bool = False,
                    workers: int = 1) -> OpponentRun:
    """Play `matches` matches of the engine team against `opponent` (see the module doc);
    `record` keeps match 0's frames for the replay; `workers` processes (0 = every core)."""
    secs = _check_run(matches, seconds)
    results = play_plan(tables, plan([opponent], matches), seed, secs, workers,
                        record=(opponent, 0) if record else None)
    numbers = merge(results, opponent)
    return OpponentRun(opponent_metrics(tables, numbers), numbers.log, numbers.recording)


def play_opponents(tables: bytes, opponents: list[str], matches: int, seed: int,
                   seconds: float | None = None, workers: int = 0,
                   record: str | None = None) -> dict[str, OpponentRun]:
    """Every opponent's `matches` matches planned together, in mixed batches over
    `workers` processes (host_trainer/evaluation/match_pool.py); the same numbers as one opponent
    at a time. `record` = an opponent whose match 0 is recorded (for a replay)."""
    secs = _check_run(matches, seconds)
    if record is not None and record not in opponents:
        raise ValueError(f"record: {record!r} is not among the opponents {opponents}")
    results = play_plan(tables, plan(opponents, matches), seed, secs, workers,
                        record=(record, 0) if record is not None else None)
    runs = {}
    for name in opponents:
        numbers = merge(results, name)
        runs[name] = OpponentRun(opponent_metrics(tables, numbers), numbers.log,
                                 numbers.recording if name == record else None)
    return runs


def engine_runs_pnn(tables: bytes) -> bool:
    """The engine computes PNN posteriors only with q values and m > 0 (engine.c)."""
    from engine_c.tables import read_tables

    t = read_tables(tables)
    return t.q_raw is not None and t.n_joint_teammates > 0


def prediction_accuracy(tables: bytes, log: DecisionLog) -> float | None:
    """Share of (decision, field player) pairs where the predicted action was taken."""
    from engine_c.tables import read_tables

    if len(log) == 0:
        return None
    a = log.arrays()
    acts = a["actions"]
    mask = decided_pairs(a)
    if not mask.any():
        return None
    if engine_runs_pnn(tables):
        pred = np.argmax(a["posteriors"], axis=-1) + 1  # first maximum, as pnn_predict
    else:
        t = read_tables(tables)
        if sum(s.shape[0] for s in t.pnn_samples) == 0:
            return None  # nothing to predict with
        from host_trainer.evaluation.float_policy import pnn_from_tables
        from host_trainer.method.pnn import joint_states

        x = joint_states(a["states"])
        pred = pnn_from_tables(tables).predict(x.reshape(-1, x.shape[-1])).reshape(acts.shape)
    return float((pred[mask] == acts[mask]).sum() / mask.sum())


def evaluate(tables: bytes, opponents: list[str], matches: int, seed: int,
             seconds: float | None = None, workers: int = 0) -> dict[str, Any]:
    """The JSON object of `mirosot eval` (see the module docstring)."""
    out: dict[str, Any] = {"tables_sha256": hashlib.sha256(tables).hexdigest(),
                           "matches": matches, "seed": seed,
                           "seconds": seconds if seconds is not None else 600.0,
                           "opponents": {}}
    for name, run in play_opponents(tables, opponents, matches, seed, seconds, workers).items():
        out["opponents"][name] = run.metrics
    return out


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100.0 * v:.1f}"


def table1(result: dict[str, Any], title: str = "") -> Any:
    """A rich Table laid out like the paper's Table 1 (prediction rate, then the success
    rates of clearance, intercept, shoot, pass), then the match columns; in %."""
    from rich.table import Table

    t = Table(title=title or f"Evaluation ({result['matches']} matches per opponent, "
              f"seed {result['seed']}) - paper Table 1 layout, %")
    for col in ("Opponent", "Pred.", "Clear", "Intercept", "Shoot", "Pass", "Goals",
                "GD/match", "Win", "Poss.", "Opp. half"):
        t.add_column(col, justify="left" if col == "Opponent" else "right", no_wrap=True)
    for name, m in result["opponents"].items():
        s = m["success"]
        t.add_row(name, _pct(m["prediction_accuracy"]), _pct(s["clear"]), _pct(s["intercept"]),
                  _pct(s["shoot"]), _pct(s["pass"]), f"{m['goals_for']}:{m['goals_against']}",
                  f"{m['goal_diff_per_match']:+.2f}", _pct(m["win_rate"]),
                  _pct(m["possession"]), _pct(m["ball_in_opponent_half"]))
    return t


def table1_markdown(result: dict[str, Any]) -> str:
    """The same table as Markdown (for report.md)."""
    head = ("| Opponent | Right rate of prediction % | Clearance % | Intercept % | Shoot % | "
            "Pass % | Goals | Goal diff / match | Win rate % | Possession % | "
            "Ball in opp. half % |")
    rows = [head, "|" + "---|" * 11]
    for name, m in result["opponents"].items():
        s = m["success"]
        rows.append(f"| {name} | {_pct(m['prediction_accuracy'])} | {_pct(s['clear'])} | "
                    f"{_pct(s['intercept'])} | {_pct(s['shoot'])} | {_pct(s['pass'])} | "
                    f"{m['goals_for']}:{m['goals_against']} | "
                    f"{m['goal_diff_per_match']:+.2f} | {_pct(m['win_rate'])} | "
                    f"{_pct(m['possession'])} | {_pct(m['ball_in_opponent_half'])} |")
    return "\n".join(rows) + "\n"


def main_eval(args: argparse.Namespace) -> int:
    """`mirosot eval` (host_trainer/cli.py)."""
    tables = resolve_tables(args.tables)
    opponents = resolve_opponents(args.opponent)
    if args.quantize_report:
        from host_trainer.evaluation.float_policy import FloatPolicy
        from host_trainer.evaluation.quantize_report import agreement_report

        out: dict[str, Any] = {"tables_sha256": hashlib.sha256(tables).hexdigest(),
                               "matches": args.matches, "seed": args.seed,
                               "seconds": args.seconds if args.seconds is not None else 600.0,
                               "opponents": {}}
        logs = []
        runs = play_opponents(tables, opponents, args.matches, args.seed, args.seconds,
                              args.workers)
        for name, run in runs.items():
            out["opponents"][name] = run.metrics
            logs.append(run.log)
        report = agreement_report(FloatPolicy.from_tables(tables), logs)
        report["tables_sha256"] = out["tables_sha256"]
        Path(args.quantize_report).write_text(json.dumps(report, indent=1, sort_keys=True))
        result = out
    else:
        result = evaluate(tables, opponents, args.matches, args.seed, args.seconds,
                          args.workers)
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        from rich.console import Console

        console = Console()
        if console.width < 110:  # the eleven columns need the room; wrap rather than cut
            console = Console(width=110)
        console.print(table1(result))
        print(f"tables sha256 {result['tables_sha256']}")
    return 0
