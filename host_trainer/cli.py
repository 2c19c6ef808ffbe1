"""`mirosot train --config FILE --out runs/NAME [--resume]`."""

from __future__ import annotations

import argparse
from typing import Any


def register(commands: Any, bench: Any) -> None:
    p = commands.add_parser("train", help="train the team (multi-agent fuzzy Q-learning + PNN)")
    p.add_argument("--config", required=True, help="TOML file of TrainConfig fields")
    p.add_argument("--out", required=True, help="run directory (checkpoint, metrics)")
    p.add_argument("--resume", action="store_true", help="continue the checkpoint in --out")
    p.add_argument("--no-progress", action="store_true", help="no live progress bar")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help="run the workers on a Ray cluster (ray.init address: auto, "
                        "ray://host:10001, local); needs the 'cluster' extra")
    p.set_defaults(func=_train)
    d = commands.add_parser("default-team",
                            help="build the shipped default team: probe runs, then the export")
    d.add_argument("--out", required=True, help="directory of the probe runs and the export")
    d.add_argument("--jobs", type=int, default=None,
                   help="probe runs side by side (default: the cores, at most 3)")
    d.add_argument("--install", action="store_true",
                   help="write the result to engine_c/data/learned.rules and default.bin")
    d.set_defaults(func=_default_team)
    _register_bench_train(bench)
    _register_bench_skills(bench)
    _register_export_eval(commands)
    from host_trainer.tools.ablate import register_bench as register_bench_ablations

    register_bench_ablations(bench)


def _train(args: argparse.Namespace) -> int:
    import sys

    from host_trainer.method.config import TrainConfig
    from host_trainer.training.run import run_training

    try:
        cfg = TrainConfig.from_toml(args.config)
        with _TrainLog(args.out, getattr(args, "command_line", "")) as log:
            trainer = run_training(cfg, args.out, resume=args.resume,
                                   progress=not args.no_progress, ray_address=args.ray)
            log.trials = trainer.trial
    except (ValueError, RuntimeError) as err:
        print(f"mirosot train: {err}", file=sys.stderr)
        return 2
    last = trainer.rows[-1] if trainer.rows else {}
    print(f"trained {trainer.trial} trials into {args.out}; last period: "
          f"win rate {last.get('win_rate', float('nan')):.2f}, "
          f"prediction accuracy {last.get('prediction_accuracy', float('nan'))}")
    return 0


class _TrainLog:
    """Appends this invocation of `mirosot train` to the run's train_command.json
    (host_trainer.tools.report.TRAIN_LOG): the command, when it started, its wall-clock seconds
    and the trials done at its end - if the training finished."""

    def __init__(self, out: str, command: str) -> None:
        from pathlib import Path

        self.path = Path(out)
        self.command = command
        self.trials: int | None = None

    def __enter__(self) -> _TrainLog:
        import datetime
        import time

        self.t0 = time.monotonic()
        self.started = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
        return self

    def __exit__(self, *exc: object) -> None:
        import json
        import time

        from host_trainer.tools.report import TRAIN_LOG, train_log

        if exc[0] is not None or self.trials is None:
            return
        entries = train_log(self.path)
        entries.append({"command": self.command, "started": self.started,
                        "seconds": round(time.monotonic() - self.t0, 1),
                        "trials": self.trials})
        (self.path / TRAIN_LOG).write_text(json.dumps(entries, indent=1) + "\n")


def _default_team(args: argparse.Namespace) -> int:
    import json
    import sys

    from engine_c.tables import TableError
    from host_trainer.tools.default_team import build_default_team

    try:
        summary = build_default_team(args.out, jobs=args.jobs, install=args.install)
    except (ValueError, RuntimeError, TableError, OSError) as err:  # RuleError is a ValueError
        print(f"mirosot default-team: {err}", file=sys.stderr)
        return 2
    team = summary["default_team"]
    print(json.dumps({"sha256": summary["sha256"], **team}, sort_keys=True))
    if not team["same_as_shipped"] and not args.install:
        print("mirosot default-team: learned.rules differs from engine_c/data/learned.rules "
              "(pass --install to ship it)", file=sys.stderr)
    return 0


# --- export, eval, report (host_trainer/tools/export.py, evaluate.py, report.py) ---------------

def _register_export_eval(commands: Any) -> None:
    ex = commands.add_parser("export", help="write a run's learned tables for the engine")
    ex.add_argument("run", help="run directory (its checkpoint.npz)")
    ex.add_argument("--out", required=True, help="table file to write (e.g. team.bin)")
    form = ex.add_mutually_exclusive_group()
    form.add_argument("--compact", action="store_true",
                      help="greedy consequents, no q values (Eq 15, 26)")
    form.add_argument("--vote", action="store_true",
                      help="greedy consequents as a one-hot q-max vote, as the expert rules play")
    form.add_argument("--safe", action="store_true",
                      help="the expert rules, changed only where the run's probes show another "
                           "action better (host_trainer/training/action_stats.py); played as "
                           "--vote")
    ex.add_argument("--confidence", type=float,
                    help="--safe: family-wise confidence of the changes (default 0.95)")
    ex.add_argument("--pool", action="append", metavar="RUN",
                    help="--safe: add this run's probe statistics (repeatable)")
    ex.add_argument("--balance", action="store_true", default=None,
                    help="--safe: weigh the opponents equally (runs grouped by the opponents "
                         "they played), instead of pooling every unit")
    ex.add_argument("--guard", action="append", metavar="RUN",
                    help="--safe: block a change this run's probes show harmful (repeatable)")
    ex.add_argument("--confirm", action="append", metavar="RUN",
                    help="--safe: the other runs only screen candidates; this run's probes "
                         "test them (repeatable; independent runs)")
    ex.add_argument("--candidates", type=int,
                    help="--confirm: rules screened (default 10)")
    ex.add_argument("--t-min", type=float,
                    help="--safe, for studies: change where t > T instead of the "
                         "family-wise bound (no confidence claim)")
    ex.add_argument("--guard-t", type=float,
                    help="--guard, for studies: block where a guard's t < -G "
                         "(default: the one-sided quantile at --confidence)")
    ex.add_argument("--min-units", type=int,
                    help="--safe: effective (trial, match, agent) units a probe and the "
                         "baseline need in a rule to be tested (default 20)")
    ex.add_argument("--c-source", metavar="FILE.c", help="also write the bytes as C (and .h)")
    ex.add_argument("--raw-q", action="store_true",
                    help="q values unscaled (default: scaled to max |q| = 8192, same decisions)")
    ex.set_defaults(func=_export)
    ev = commands.add_parser("eval", help="play full matches with the C engine vs the tiers")
    ev.add_argument("--tables", default="default",
                    help="table file, 'default' (the shipped team) or 'expert' (the expert rules)")
    ev.add_argument("--opponent", default="all",
                    help="tier1..tier4, expert (the expert rule base on the C engine), "
                         "tables:PATH (the C engine on a table file), a comma-separated "
                         "list of these, or all (the four tiers)")
    ev.add_argument("--matches", type=int, default=20, help="matches per opponent")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--seconds", type=float, default=None,
                    help="match seconds (default: the full 2 x 5 min)")
    ev.add_argument("--workers", type=int, default=0,
                    help="processes for the matches (0 = every core; the result is the same)")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.add_argument("--quantize-report", metavar="FILE.json",
                    help="also write the float-vs-fixed decision report of these matches")
    ev.set_defaults(func=_eval)
    rp = commands.add_parser("report", help="a run's report: Table 1, Fig. 7-11, a replay")
    rp.add_argument("run", help="run directory")
    rp.add_argument("--out", required=True, help="report directory")
    rp.add_argument("--matches", type=int, default=4, help="evaluation matches per tier")
    rp.add_argument("--seconds", type=float, default=None, help="match seconds (default full)")
    rp.add_argument("--seed", type=int, default=0)
    rp.add_argument("--references", default="all",
                    help="opponents the two references (the untrained start, the shipped "
                         "default team) play on the same seeds: as --opponent of eval, or ''")
    rp.add_argument("--workers", type=int, default=0,
                    help="processes for the matches (0 = every core; the result is the same)")
    rp.set_defaults(func=_report)


def _export(args: argparse.Namespace) -> int:
    import json
    import sys
    from pathlib import Path

    from engine_c.tables import TableError
    from host_trainer.tools.export import (
        atomic_write,
        export_safe,
        export_tables,
        write_c_source,
    )

    # given only: export_safe's defaults are the documented ones
    safe_options = {k: v for k, v in (("confidence", args.confidence),
                                      ("min_units", args.min_units), ("pool", args.pool),
                                      ("balance", args.balance), ("guard", args.guard),
                                      ("confirm", args.confirm), ("candidates", args.candidates),
                                      ("t_min", args.t_min), ("guard_t", args.guard_t))
                    if v is not None}
    if args.candidates is not None and not args.confirm:
        print("mirosot export: --candidates needs --confirm", file=sys.stderr)
        return 2
    if args.guard_t is not None and not args.guard:
        print("mirosot export: --guard-t needs --guard", file=sys.stderr)
        return 2
    if safe_options and not args.safe:
        print("mirosot export: --confidence, --min-units, --pool, --balance, --guard, "
              "--confirm, --candidates, --t-min and --guard-t need --safe", file=sys.stderr)
        return 2
    try:
        if args.safe:
            data, summary = export_safe(args.run, **safe_options)
        else:
            data, summary = export_tables(args.run, compact=args.compact,
                                          scale_q=not args.raw_q, vote=args.vote)
        atomic_write(Path(args.out), data)
        if args.c_source:
            c_path, h_path = write_c_source(data, args.c_source)
            summary["c_source"] = [str(c_path), str(h_path)]
    except (ValueError, TableError, OSError) as err:
        print(f"mirosot export: {err}", file=sys.stderr)
        return 2
    summary["out"] = args.out
    print(json.dumps(summary, sort_keys=True))
    return 0


def _eval(args: argparse.Namespace) -> int:
    import sys

    from engine_c.tables import TableError
    from host_trainer.evaluation.evaluate import main_eval

    try:
        return main_eval(args)
    except (ValueError, TableError, OSError) as err:
        print(f"mirosot eval: {err}", file=sys.stderr)
        return 2


def _report(args: argparse.Namespace) -> int:
    import sys

    from engine_c.tables import TableError
    from host_trainer.tools.report import write_report

    try:
        path = write_report(args.run, args.out, matches=args.matches, seconds=args.seconds,
                            seed=args.seed, references=args.references, workers=args.workers,
                            command=getattr(args, "command_line", ""))
    except (ValueError, TableError, OSError) as err:
        print(f"mirosot report: {err}", file=sys.stderr)
        return 2
    # End with what a newcomer wants to see: the Table 1 summary and where the report is.
    import json

    from rich.console import Console

    from host_trainer.evaluation.evaluate import table1

    result = json.loads((path.parent / "eval.json").read_text())
    console = Console()
    if not console.is_terminal:  # a pipe or a log: do not squeeze the table to 80 columns
        console = Console(width=120)
    console.print(table1(result, title=f"Table 1 of {args.run} (C engine as on site)"))
    print(f"report written to {path} (open {path.parent / 'report.html'} in a browser)")
    return 0


def _record(out: Any, name: str, result: dict[str, Any], markdown_text: str) -> None:
    """A benchmark's record for benchmarks/: NAME.json (the result) and NAME.md (its page)."""
    import json

    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    (out / f"{name}.md").write_text(markdown_text)


# --- bench skills (host_trainer/evaluation/scenarios.py) -----------------------------------

def _register_bench_skills(bench: Any) -> None:
    b = bench.add_parser("skills", help="skill scenario suite: success rate, median time")
    b.add_argument("--json", action="store_true", help="print one JSON object only")
    b.add_argument("--runs", type=int, default=100, help="seeded episodes per scenario")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--tables", default="default", help="table file, or 'default'")
    b.add_argument("--only", default=None, help="comma-separated scenario names")
    b.add_argument("--record", metavar="DIR", help="also write DIR/skills.json and DIR/skills.md")
    b.set_defaults(func=_bench_skills)


def _bench_skills(args: argparse.Namespace) -> int:
    import json
    import sys
    from pathlib import Path

    from host_trainer.evaluation.scenarios import suite_markdown, suite_report

    try:
        tables = None if args.tables == "default" else Path(args.tables).read_bytes()
        names = None if args.only is None else [n for n in args.only.split(",") if n]
        report = suite_report(args.runs, args.seed, names, tables)
    except (ValueError, OSError) as err:
        print(f"mirosot bench skills: {err}", file=sys.stderr)
        return 2
    if args.record:
        _record(Path(args.record), "skills", report, suite_markdown(report))
    print(json.dumps(report, sort_keys=True) if args.json else suite_markdown(report))
    return 0


# --- bench train (host_trainer/training/bench.py) ------------------------------------------

def _register_bench_train(bench: Any) -> None:
    b = bench.add_parser("train", help="training throughput (decision steps/s, match "
                         "frames/s), 1 vs 2 workers, m = 3 and m = 1")
    b.add_argument("--json", action="store_true", help="print one JSON object only")
    b.add_argument("--quick", action="store_true", help="one short block (a smoke run)")
    b.add_argument("--blocks", type=int, default=3, help="timed blocks per worker count")
    b.add_argument("--matches", type=int, default=None,
                   help="matches per trial, split over the workers (default 256)")
    b.add_argument("--record", metavar="DIR", help="also write DIR/train.json and DIR/train.md")
    b.set_defaults(func=_bench_train)


def _bench_train(args: argparse.Namespace) -> int:
    import json
    import sys
    from pathlib import Path

    from host_trainer.training.bench import markdown, run

    try:
        result = run(blocks=args.blocks, quick=args.quick, matches=args.matches)
    except (ValueError, RuntimeError) as err:
        print(f"mirosot bench train: {err}", file=sys.stderr)
        return 2
    if args.record:
        _record(Path(args.record), "train", result, markdown(result))
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        print(markdown(result))
    return 0
