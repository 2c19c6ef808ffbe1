"""`mirosot bench ablations`: which parts of the method matter (issue 5, "What to show").

Every variant trains from the same base config and the same training seed, is exported
to engine tables (host_trainer.tools.export) and plays the same evaluation matches (the C
engine as on site, host_trainer.evaluation.evaluate, seeds `sim.match.derive_seeds(seed)` for
every tier) against tier1..tier4. The variants (`variants`):

- `full`: the base config (the method as configured);
- `uniform_teammates`: `teammate_prediction = "uniform"` - no PNN, Eq 12-13 weight the
  teammates' actions 1/6 each (the tables then carry no PNN samples, so the engine's
  posteriors are uniform too);
- `no_sharing`: `sharing_period = 0` - no policy sharing (Eq 34) in training; the
  export still averages the four agents' tables once, since the engine holds one table;
- `sharing_P` for two other periods P (`other_sharing_periods`);
- `selection_qmax` or `selection_eq26`: the selection the base does not use;
- `independent`: `n_joint_teammates = 0` - independent learners, q over own actions;
- `full_seedS` (`replicates` of them): the full method trained from another seed and
  evaluated on the same matches, which measures the spread that the training seed
  alone produces - a variant's difference from `full` inside that spread is noise.

Layout of `--out DIR` (every step is skipped when its file exists, so a killed run goes
on where it stopped; a variant's training resumes from its checkpoint):
`DIR/<variant>/run/` (the training run), `timing.json` (training wall/CPU seconds and
decision steps over the trials this process timed), `team.bin`, `eval_<tier>.json`,
`result.json`; `DIR/expert/` holds the evaluation of the packaged expert tables (the
reference every learned team must beat); `DIR/ablations.json` and `DIR/ablations.md`
the summary.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from host_trainer.method.config import TrainConfig
from host_trainer.training.bench import machine

TIERS = ("tier1", "tier2", "tier3", "tier4")
SUCCESS_NAMES = ("clear", "intercept", "shoot", "pass")
CHECKPOINT = "checkpoint.npz"
FORMAT = "mirosot-ablations-1"

# The base of the recorded run (benchmarks/ablations.md): sized so that the whole
# ablation (8 trainings, 9 evaluations) takes about 40 minutes on the shared 2-core VM.
ABLATION_BASE: dict[str, Any] = dict(
    seed=0, matches=8, trials=24, trial_seconds=10.0, decision_frames=6,
    n_joint_teammates=3, selection="eq26", sharing_period=4, pnn_relabel_period=4,
    eval_period=4, checkpoint_period=4, promote_win_rate=0.5, promote_min_trials=4,
    final_tier_fraction=0.25, curriculum=list(TIERS), workers=1,
)
EVAL_MATCHES = 12
EVAL_SECONDS = 90.0
# `--quick`: a smoke run of every step (about 15 s), nothing learned.
QUICK_BASE: dict[str, Any] = dict(
    seed=0, matches=2, trials=2, trial_seconds=3.6, decision_frames=6, n_joint_teammates=1,
    sharing_period=1, pnn_relabel_period=1, eval_period=1, checkpoint_period=1,
    curriculum=["tier1"], workers=1,
)
QUICK_EVAL_MATCHES = 1
QUICK_EVAL_SECONDS = 1.5


@dataclass(frozen=True)
class Variant:
    """One ablation: a name (stable, used as a directory and JSON key), what it tests,
    and the config fields it changes from the base."""

    name: str
    what: str
    changes: dict[str, Any]

    def config(self, base: TrainConfig) -> TrainConfig:
        return replace(base, **self.changes)


def other_sharing_periods(period: int, trials: int) -> list[int]:
    """Two sharing periods besides `period` (> 0): every trial and twice as rarely, else
    four times as rarely or once more; only periods that share at least once (<= trials)."""
    out: list[int] = []
    for p in (1, 2 * period, 4 * period, period + 1):
        if p != period and p <= trials and p not in out:
            out.append(p)
    return out[:2]


def variants(base: TrainConfig, replicates: int = 0) -> list[Variant]:
    """The issue's ablations of `base` (see the module docstring), then `replicates`
    seed replicates of the full method."""
    if base.sharing_period == 0:
        raise ValueError("the base config must share policies (sharing_period > 0): "
                         "the ablation switches sharing off and tries other periods")
    if base.n_joint_teammates == 0:
        raise ValueError("the base config must learn joint actions (n_joint_teammates > 0): "
                         "the ablation compares it with independent learners")
    if base.teammate_prediction != "pnn":
        raise ValueError("the base config must predict teammates with the PNN "
                         "(teammate_prediction = 'pnn')")
    if replicates < 0:
        raise ValueError(f"replicates must be >= 0, got {replicates}")
    other = "qmax" if base.selection == "eq26" else "eq26"
    out = [
        Variant("full", "the method as configured", {}),
        Variant("uniform_teammates", "no PNN: teammates weighted 1/6 in Eq 12-13",
                {"teammate_prediction": "uniform"}),
        Variant("no_sharing", "no policy sharing (Eq 34) in training",
                {"sharing_period": 0}),
    ]
    for p in other_sharing_periods(base.sharing_period, base.trials):
        out.append(Variant(f"sharing_{p}", f"policy sharing every {p} trials "
                           f"(base: {base.sharing_period})", {"sharing_period": p}))
    what = ("q-max selection instead of Eq 15 + 26" if other == "qmax"
            else "Eq 15 + 26 selection instead of q-max")
    out.append(Variant(f"selection_{other}", what, {"selection": other}))
    out.append(Variant("independent", "independent learners: no teammates in the joint "
                       "action (n_joint_teammates = 0)", {"n_joint_teammates": 0}))
    for i in range(1, replicates + 1):
        seed = base.seed + i
        out.append(Variant(f"full_seed{seed}", f"the full method trained from seed {seed} "
                           "(spread of the training seed)", {"seed": seed}))
    return out


# --- small file helpers --------------------------------------------------------------

def _atomic_json(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(data, indent=1, sort_keys=True, allow_nan=False) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _plain(obj: Any) -> Any:
    """JSON-ready copy: numpy scalars as Python numbers, NaN/inf as None (undefined rates)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, str | bytes):
        obj = obj.item()  # numpy scalar
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _read_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def _log(quiet: bool, text: str) -> None:
    if not quiet:
        print(f"[{time.strftime('%H:%M:%S')}] {text}", flush=True)


# --- one variant: train, export, evaluate --------------------------------------------

def train_variant(cfg: TrainConfig, run_dir: Path, timing_path: Path) -> dict[str, Any]:
    """Train `cfg` into run_dir, resuming its checkpoint if there is one; returns the
    timing: wall and CPU seconds and decision steps of the trials timed (all of them
    unless a resume lost the time of trials played before a kill)."""
    from host_trainer.training.run import make_trainer

    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.json").write_text(json.dumps(cfg.to_dict(), indent=1))
    timing: dict[str, Any] = {"timed_trials": 0, "wall_s": 0.0, "cpu_s": 0.0, "decisions": 0,
                              "trial": 0}
    if timing_path.exists():
        timing = _read_json(timing_path)
    trainer = make_trainer(cfg, run_dir)
    try:
        if (run_dir / CHECKPOINT).exists():
            try:
                trainer.load()
            except ValueError as err:
                raise ValueError(f"{run_dir}: {err}; remove that directory to retrain it "
                                 "with this config") from None
        # a kill after a checkpoint but before its timing record loses those trials' time
        timing["trial"] = trainer.trial
        while trainer.trial < cfg.trials:
            w0, c0 = time.perf_counter(), time.process_time()
            stats = trainer.step_trial()
            timing["wall_s"] += time.perf_counter() - w0
            timing["cpu_s"] += time.process_time() - c0
            timing["decisions"] += stats.decisions
            timing["timed_trials"] += 1
            timing["trial"] = trainer.trial
            if trainer.trial % cfg.checkpoint_period == 0 or trainer.trial == cfg.trials:
                _atomic_json(timing_path, timing)  # right after the trainer's checkpoint
    finally:
        trainer.close()
    _atomic_json(timing_path, timing)
    timing = dict(timing)
    timing["trials"] = cfg.trials
    timing["decision_steps_per_s"] = (timing["decisions"] / timing["wall_s"]
                                      if timing["wall_s"] > 0 else None)
    timing["rows"] = trainer.rows
    return timing


def evaluate_tables(tables: bytes, vdir: Path, matches: int, seed: int, seconds: float,
                    quiet: bool = True) -> dict[str, Any]:
    """host_trainer.evaluation.evaluate's metrics per tier, each tier cached in
    vdir/eval_<tier>.json (keyed by the tables' hash and the evaluation settings)."""
    from host_trainer.evaluation.evaluate import play_evaluation

    sha = hashlib.sha256(tables).hexdigest()
    key = {"tables_sha256": sha, "matches": matches, "seed": seed, "seconds": seconds}
    out: dict[str, Any] = {**key, "opponents": {}, "wall_s": 0.0}
    for tier in TIERS:
        path = vdir / f"eval_{tier}.json"
        if path.exists():
            cached = _read_json(path)
            if cached.get("key") == key:
                out["opponents"][tier] = cached["metrics"]
                out["wall_s"] += cached["wall_s"]
                continue
        t0 = time.perf_counter()
        metrics = play_evaluation(tables, tier, matches, seed, seconds).metrics
        wall = time.perf_counter() - t0
        _atomic_json(path, {"key": key, "metrics": metrics, "wall_s": wall})
        out["opponents"][tier] = metrics
        out["wall_s"] += wall
        _log(quiet, f"  {vdir.name} vs {tier}: {metrics['goals_for']}:"
             f"{metrics['goals_against']} in {wall:.0f} s")
    return out


def run_variant(v: Variant, base: TrainConfig, out: Path, matches: int, seed: int,
                seconds: float, quiet: bool = True) -> dict[str, Any]:
    """Train, export and evaluate one variant (each step skipped if already done)."""
    from host_trainer.tools.export import atomic_write, export_tables

    cfg = v.config(base)
    vdir = out / v.name
    result_path = vdir / "result.json"
    if result_path.exists():
        done = _read_json(result_path)
        if (done.get("config") == cfg.to_dict() and done.get("eval", {}).get("matches") == matches
                and done["eval"].get("seed") == seed and done["eval"].get("seconds") == seconds):
            _log(quiet, f"{v.name}: done before, skipped")
            return done
    vdir.mkdir(parents=True, exist_ok=True)
    _log(quiet, f"{v.name}: training ({v.what})")
    timing = train_variant(cfg, vdir / "run", vdir / "timing.json")
    data, summary = export_tables(vdir / "run")
    atomic_write(vdir / "team.bin", data)
    _log(quiet, f"{v.name}: trained in {timing['wall_s']:.0f} s; evaluating")
    ev = evaluate_tables(data, vdir, matches, seed, seconds, quiet)
    result = {"name": v.name, "what": v.what, "changes": v.changes, "config": cfg.to_dict(),
              "training": timing, "export": summary, "eval": ev}
    result = _plain(result)
    _atomic_json(result_path, result)
    return result


def run_expert(out: Path, matches: int, seed: int, seconds: float,
               quiet: bool = True) -> dict[str, Any]:
    """The expert rule base's tables on the same matches (no training)."""
    from sim.engine_team import expert_tables

    vdir = out / "expert"
    vdir.mkdir(parents=True, exist_ok=True)
    _log(quiet, "expert: evaluating the expert rule base")
    ev = evaluate_tables(expert_tables(), vdir, matches, seed, seconds, quiet)
    return {"name": "expert", "what": "the expert rule base (not trained)",
            "changes": {}, "config": None, "training": None, "export": None, "eval": ev}


# --- summary -------------------------------------------------------------------------

def summarise(result: dict[str, Any]) -> dict[str, Any]:
    """The table row of one variant: per-tier goal difference per match, mean win rate and
    possession over the tiers, success rates pooled over the tiers (successes / attempts,
    host_trainer.evaluation.attempts; skill episodes in records made before it), prediction accuracy
    (mean over tiers; None without a predictor), training decision steps/s and wall
    seconds."""
    opp = result["eval"]["opponents"]
    row: dict[str, Any] = {"name": result["name"], "what": result["what"]}
    row["goal_diff_per_match"] = {t: opp[t]["goal_diff_per_match"] for t in TIERS if t in opp}
    gd = list(row["goal_diff_per_match"].values())
    row["mean_goal_diff_per_match"] = sum(gd) / len(gd) if gd else None
    for key in ("win_rate", "possession", "ball_in_opponent_half"):
        vals = [opp[t][key] for t in opp]
        row[key] = sum(vals) / len(vals) if vals else None
    row["success"] = {}
    for name in SUCCESS_NAMES:
        # "attempts" (host_trainer.evaluation.attempts); records older than it have "episodes"
        tried = {t: opp[t].get("attempts", opp[t].get("episodes"))[name] for t in opp}
        started = sum(tried.values())
        won = sum(round((opp[t]["success"][name] or 0.0) * tried[t]) for t in opp)
        row["success"][name] = won / started if started else None
    cfg = result.get("config") or {}
    acc = [opp[t]["prediction_accuracy"] for t in opp if opp[t]["prediction_accuracy"] is not None]
    # uniform posteriors have no prediction: the engine's argmax of 1/6 is shoot (tie rule)
    row["prediction_accuracy"] = (None if cfg.get("teammate_prediction") == "uniform" or not acc
                                  else sum(acc) / len(acc))
    tr = result.get("training")
    row["train_decision_steps_per_s"] = None if tr is None else tr["decision_steps_per_s"]
    # the wall-clock rate follows the machine's load; per CPU second compares the variants
    row["train_decision_steps_per_cpu_s"] = (None if tr is None or not tr["cpu_s"]
                                             else tr["decisions"] / tr["cpu_s"])
    row["train_wall_s"] = None if tr is None else tr["wall_s"]
    row["train_cpu_s"] = None if tr is None else tr["cpu_s"]
    row["eval_wall_s"] = result["eval"]["wall_s"]
    return row


def run_ablations(base: TrainConfig, out: str | Path, matches: int = EVAL_MATCHES,
                  seconds: float = EVAL_SECONDS, seed: int | None = None,
                  replicates: int = 1, expert: bool = True, quiet: bool = True,
                  command: str = "mirosot bench ablations") -> dict[str, Any]:
    """Run every variant into `out` and return (and write) the summary. `seed` replaces the
    base's training seed and is the evaluation seed of every variant (default: the base's)."""
    if isinstance(matches, bool) or not isinstance(matches, int) or not 1 <= matches <= 4096:
        raise ValueError(f"matches must be an integer 1..4096, got {matches!r}")
    if not 0.0 < seconds <= 600.0:
        raise ValueError(f"seconds must be in (0, 600], got {seconds}")
    if seed is not None:
        base = replace(base, seed=seed)
    seed = base.seed
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = machine()
    t0 = time.perf_counter()
    results = [run_variant(v, base, out, matches, seed, seconds, quiet)
               for v in variants(base, replicates)]
    if expert:
        results.append(run_expert(out, matches, seed, seconds, quiet))
    rows = [summarise(r) for r in results]
    summary = {
        "format": FORMAT, "command": command, "base_config": base.to_dict(),
        "eval": {"matches": matches, "seconds": seconds, "seed": seed, "tiers": list(TIERS)},
        "machine": started, "wall_s_this_call": time.perf_counter() - t0,
        "rows": rows, "spread": seed_spread(rows),
        "variants": {r["name"]: {k: r[k] for k in ("what", "changes", "export", "training")}
                     for r in results},
    }
    summary = _plain(summary)
    _atomic_json(out / "ablations.json", summary)
    (out / "ablations.md").write_text(markdown(summary), encoding="utf-8")
    return summary


def seed_spread(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Over `full` and its seed replicates: the range (max - min) of the main numbers,
    and min / max / mean / sample sd of the mean goal difference per match."""
    reps = [r for r in rows if r["name"] == "full" or r["name"].startswith("full_seed")]
    if len(reps) < 2:
        return None
    out: dict[str, Any] = {"runs": [r["name"] for r in reps]}
    for key in ("mean_goal_diff_per_match", "win_rate", "possession"):
        vals = [r[key] for r in reps if r[key] is not None]
        out[key] = max(vals) - min(vals) if vals else None
    gd = [r["mean_goal_diff_per_match"] for r in reps]
    mean = sum(gd) / len(gd)
    out["gd_min"], out["gd_max"], out["gd_mean"] = min(gd), max(gd), mean
    out["gd_sd"] = math.sqrt(sum((v - mean) ** 2 for v in gd) / (len(gd) - 1))
    for tier in TIERS:
        vals = [r["goal_diff_per_match"][tier] for r in reps if tier in r["goal_diff_per_match"]]
        out[f"goal_diff_per_match_{tier}"] = max(vals) - min(vals) if vals else None
    return out


def _f(v: float | None, fmt: str = "{:+.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100.0 * v:.0f}"


def markdown(summary: dict[str, Any]) -> str:
    """The summary as a page: two tables (matches; skills and training), the mechanical
    reading against the seed spread, the settings."""
    rows, ev, m = summary["rows"], summary["eval"], summary["machine"]
    full = next((r for r in rows if r["name"] == "full"), None)
    spread = summary.get("spread")
    # the reference: the mean over the full method's seeds when there are replicates
    ref = (spread["gd_mean"] if spread else
           None if full is None else full["mean_goal_diff_per_match"])
    ref_name = f"mean of the {len(spread['runs'])} full seeds" if spread else "full"
    lines = [
        "# Ablations (issue 5)",
        "",
        f"Command: `{summary['command']}`. Every variant trains from the same base config and "
        f"training seed {summary['base_config']['seed']} and plays the same "
        f"{ev['matches']} evaluation matches of {ev['seconds']:g} s per tier (seed "
        f"{ev['seed']}, C engine as on site, noisy vision).",
        "",
        "## Matches",
        "",
        "| variant | what changed | GD/match tier1 | tier2 | tier3 | tier4 | mean GD/match "
        f"| vs {ref_name} | win % | possession % | ball in opp. half % |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        gd = r["goal_diff_per_match"]
        delta = (None if ref is None or r["mean_goal_diff_per_match"] is None
                 else r["mean_goal_diff_per_match"] - ref)
        lines.append(
            f"| {r['name']} | {r['what']} | " + " | ".join(_f(gd.get(t)) for t in TIERS)
            + f" | {_f(r['mean_goal_diff_per_match'])} | {_f(delta)} | {_pct(r['win_rate'])} | "
            f"{_pct(r['possession'])} | {_pct(r['ball_in_opponent_half'])} |")
    lines += [
        "",
        "## Skills, prediction, training cost",
        "",
        "Success rates are pooled over the four tiers (successes / attempts, "
        "host_trainer.evaluation.attempts; successful / started skill episodes in records made "
        "before it); "
        "prediction accuracy is the mean over the tiers ('-' without a predictor).",
        "",
        "| variant | clear % | intercept % | shoot % | pass % | prediction % "
        "| train decision steps/s | per CPU s | train wall s | train CPU s | eval wall s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        s = r["success"]
        lines.append(
            f"| {r['name']} | " + " | ".join(_pct(s[n]) for n in SUCCESS_NAMES)
            + f" | {_pct(r['prediction_accuracy'])} | "
            f"{_f(r['train_decision_steps_per_s'], '{:.0f}')} | "
            f"{_f(r['train_decision_steps_per_cpu_s'], '{:.0f}')} | "
            f"{_f(r['train_wall_s'], '{:.0f}')} | {_f(r['train_cpu_s'], '{:.0f}')} | "
            f"{r['eval_wall_s']:.0f} |")
    lines += ["", "## Against the seed spread", ""]
    if spread is None or full is None:
        lines.append("No seed replicate was run (`--replicates 0`), so there is no measure "
                     "of the noise: read small differences as noise.")
    else:
        lo, hi = spread["gd_min"], spread["gd_max"]
        lines.append(f"Over {len(spread['runs'])} training seeds ({', '.join(spread['runs'])}) "
                     f"the full method's mean GD/match lies in [{lo:+.2f}, {hi:+.2f}] (mean "
                     f"{spread['gd_mean']:+.2f}, sd {spread['gd_sd']:.2f}); win rate varies by "
                     f"{100 * spread['win_rate']:.0f} points, possession by "
                     f"{100 * spread['possession']:.0f} points. A variant inside that range is "
                     "within the noise of the training seed (each variant has one seed, so one "
                     "outside it is a hint, not proof):")
        lines.append("")
        for r in rows:
            if r is full or r["name"].startswith("full_seed") or r["name"] == "expert":
                continue
            v = r["mean_goal_diff_per_match"]
            verdict = ("inside the seed range: noise" if lo <= v <= hi
                       else "above every full seed" if v > hi else "below every full seed")
            lines.append(f"- `{r['name']}`: {v:+.2f} -> {verdict}")
    c = summary["base_config"]
    lines += [
        "",
        "## Settings",
        "",
        f"Base config: trials {c['trials']} x {c['matches']} matches x {c['trial_seconds']:g} s, "
        f"decision_frames {c['decision_frames']}, n_joint_teammates {c['n_joint_teammates']}, "
        f"selection {c['selection']}, sharing_period {c['sharing_period']}, curriculum "
        f"{', '.join(c['curriculum'])}, workers {c['workers']} (full config in the JSON).",
        "",
        f"Machine: {m['nproc']} CPUs ({m['cpu_model']}), Python {m['python']}; 1-minute load "
        f"average at the start {m['load_average_1min_at_start']} (shared with other work: "
        "timings are loaded).",
        "",
    ]
    return "\n".join(lines)


# --- CLI: mirosot bench ablations ------------------------------------------------------

def register_bench(bench: Any) -> None:
    b = bench.add_parser("ablations", help="train and evaluate the ablations of the method")
    b.add_argument("--config", default=None,
                   help="base TOML of TrainConfig fields (default: the recorded run's base)")
    b.add_argument("--trials", type=int, default=None, help="override the base's trials")
    b.add_argument("--matches", type=int, default=None,
                   help=f"evaluation matches per tier (default {EVAL_MATCHES})")
    b.add_argument("--seconds", type=float, default=None,
                   help=f"evaluation match seconds (default {EVAL_SECONDS:g})")
    b.add_argument("--seed", type=int, default=None,
                   help="training seed of every variant and the evaluation seed")
    b.add_argument("--replicates", type=int, default=1,
                   help="extra seeds of the full method, for the noise band")
    b.add_argument("--no-expert", action="store_true", help="skip the expert reference row")
    b.add_argument("--quick", action="store_true",
                   help="smoke size (tiny base, 1 short match per tier; a temporary --out)")
    b.add_argument("--json", action="store_true", help="print the summary JSON only")
    b.add_argument("--out", default=None,
                   help="work directory (resumable) and where ablations.md/.json go "
                        "(default runs/ablations)")
    b.add_argument("--record", metavar="DIR",
                   help="also write DIR/ablations.json and DIR/ablations.md")
    b.set_defaults(func=_bench_ablations)


def _command(args: argparse.Namespace) -> str:
    parts = ["mirosot bench ablations"]
    if args.quick:
        parts.append("--quick")
    for flag in ("config", "trials", "matches", "seconds", "seed", "replicates", "out"):
        v = getattr(args, flag)
        if v is not None:
            parts.append(f"--{flag} {v:g}" if isinstance(v, float) else f"--{flag} {v}")
    if args.no_expert:
        parts.append("--no-expert")
    return " ".join(parts)


def _bench_ablations(args: argparse.Namespace) -> int:
    import sys
    import tempfile

    matches = args.matches if args.matches is not None else (
        QUICK_EVAL_MATCHES if args.quick else EVAL_MATCHES)
    seconds = args.seconds if args.seconds is not None else (
        QUICK_EVAL_SECONDS if args.quick else EVAL_SECONDS)
    try:
        base = (TrainConfig.from_toml(args.config) if args.config
                else TrainConfig.from_dict(dict(QUICK_BASE if args.quick else ABLATION_BASE)))
        if args.trials is not None:
            base = replace(base, trials=args.trials)
        with tempfile.TemporaryDirectory(prefix="mirosot-ablations-") as tmp:
            out = args.out or (tmp if args.quick else "runs/ablations")
            summary = run_ablations(base, out, matches=matches, seconds=seconds,
                                    seed=args.seed, replicates=args.replicates,
                                    expert=not args.no_expert, quiet=args.json,
                                    command=_command(args))
        if args.record:
            rec = Path(args.record)
            rec.mkdir(parents=True, exist_ok=True)
            _atomic_json(rec / "ablations.json", summary)
            (rec / "ablations.md").write_text(markdown(summary), encoding="utf-8")
    except (ValueError, RuntimeError, OSError) as err:
        print(f"mirosot bench ablations: {err}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(markdown(summary))
    return 0
