"""The shipped default team, from committed configs by one command.

`mirosot default-team --out runs/default-team [--jobs N] [--install]`

1. Three probe runs (host_trainer/configs/probe_expert.toml, probe_tier4.toml,
   probe_tier3.toml): the frozen expert team, each against one opponent, probing
   3 % of its decision ticks (docs/training.md "Safe export"). They run side by side,
   `--jobs` at a time (default: the machine's cores, at most 3), each into its own
   directory under --out; a run already there is resumed (a finished one is only
   loaded), so the command can be killed and started again. A lock file per run
   refuses a second writer (a worker left over from a killed call).
2. The export the shipped team was chosen by (EXPORT_OPTIONS): a rule's action is
   changed from the expert's where the probes against the expert team give t > 3 for
   another action and that action's t is >= 0 against tier4 and tier3 (`mirosot export
   RUN --safe --guard ... --t-min 3 --guard-t 0`). A fixed-threshold selection, not the
   95 % family-wise gate: the gate changes 0-1 rules on this much data. Why this rule
   and what it gave in matches: benchmarks/learned_team.md, sessions 8 and 9.
3. Writes --out/team.bin and team.json (the export and its summary) and
   --out/learned.rules: the changes as lines of the rule grammar (engine_c/rules.py),
   each with its t values. `--install` copies learned.rules to engine_c/data/ and
   rewrites engine_c/data/default.bin (engine_c/make_default.py), which is
   expert.rules with learned.rules written over it.

Everything is seeded, so the same configs give the same learned.rules on any machine
(the runs are single-process); the summary says whether they equal the shipped file.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import multiprocessing
import os
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@dataclass(frozen=True)
class Probe:
    """One probe run: its directory name under --out and its committed config."""

    name: str
    config: Path


# Longest first, so that two jobs finish together (110 trials, then 55 + 55).
PROBES = (Probe("expert", CONFIGS / "probe_expert.toml"),
          Probe("tier4", CONFIGS / "probe_tier4.toml"),
          Probe("tier3", CONFIGS / "probe_tier3.toml"))
GATED = "expert"  # the run whose probes select the changes; the others guard
EXPORT_OPTIONS: dict[str, Any] = {"t_min": 3.0, "guard_t": 0.0}


@contextmanager
def run_lock(run_dir: Path) -> Iterator[None]:
    """Hold run_dir/.lock: a second writer of the same checkpoint (say a worker left over
    from a killed call) is refused instead of racing it."""
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / ".lock", "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"another process is training {run_dir} (its .lock is held); "
                             "wait for it or stop it") from None
        yield


def train_probe(config_path: str, out_dir: str) -> dict[str, Any]:
    """Train (or resume, or only load a finished) probe run; its trials and wall time."""
    from host_trainer.method.config import TrainConfig
    from host_trainer.training.run import run_training
    from host_trainer.training.train import CHECKPOINT

    cfg = TrainConfig.from_toml(config_path)
    start = time.perf_counter()
    with run_lock(Path(out_dir)):
        resume = (Path(out_dir) / CHECKPOINT).exists()
        trainer = run_training(cfg, out_dir, resume=resume, progress=False)
    return {"run": out_dir, "config": config_path, "trials": trainer.trial,
            "resumed": resume, "seconds": round(time.perf_counter() - start, 1)}


def _log_done(name: str, result: dict[str, Any], log: Any) -> None:
    print(f"default-team: probe run {name} done ({result['seconds']} s)", file=log)


def train_probes(out: Path, probes: tuple[Probe, ...], jobs: int,
                 log: Any = sys.stderr) -> list[dict[str, Any]]:
    """Every probe run, `jobs` processes at a time (spawned: no engine state is forked)."""
    if jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {jobs}")
    for probe in probes:
        if not probe.config.is_file():
            raise ValueError(f"probe config {probe.config} does not exist")
    if jobs == 1:
        done = []
        for p in probes:
            done.append(train_probe(str(p.config), str(out / p.name)))
            _log_done(p.name, done[-1], log)
        return done
    context = multiprocessing.get_context("spawn")
    results: dict[str, dict[str, Any]] = {}
    failed: list[str] = []
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        futures = {pool.submit(train_probe, str(p.config), str(out / p.name)): p.name
                   for p in probes}
        for future in as_completed(futures):
            name = futures[future]
            try:
                results[name] = future.result()
            except Exception as err:  # reported now; the other runs go on (checkpointed)
                failed.append(f"{name}: {err}")
                print(f"default-team: probe run {name} failed: {err}", file=log)
                continue
            _log_done(name, results[name], log)
    if failed:
        raise RuntimeError("probe runs failed (" + "; ".join(failed) + ")")
    return [results[p.name] for p in probes]


def learned_rules_text(summary: dict[str, Any], command: str) -> str:
    """learned.rules: one fully specified rule line per change of a --safe export."""
    from engine_c.rules import ACTIONS, rule_line

    lines = [
        "# The learned part of the shipped default team: rules whose action differs from",
        "# expert.rules. engine_c/make_default.py compiles expert.rules, then these lines",
        "# over it, into default.bin. Written by `mirosot default-team --install`",
        "# (host_trainer/tools/default_team.py, docs/training.md \"The shipped default team\");",
        "# re-run that rather than edit by hand. Each change is a rule where probes of the",
        "# expert team (uniform random actions on 3 % of its decisions) gave the new action",
        "# a larger team return (Eq 32, discounted over ~5 s) than the expert's action:",
        "# t = advantage / standard error, against each opponent the probes played.",
        f"#   {command}",
        "",
    ]
    for change in summary["safe"]["changes"]:
        t_text = ", ".join(f"{label} {t:.2f}" if t is not None else f"{label} untested"
                           for label, t in sorted(change["t_by_group"].items()))
        lines.append(f"# rule {change['rule']}: {ACTIONS[change['from'] - 1]} -> "
                     f"{ACTIONS[change['to'] - 1]}; t: {t_text}")
        lines.append(rule_line(change["rule"], change["to"]))
    if not summary["safe"]["changes"]:
        lines.append("# (no rule changed: the shipped team is the expert rule base)")
    return "\n".join(lines) + "\n"


def build_default_team(out_dir: str | Path, jobs: int | None = None, install: bool = False,
                       probes: tuple[Probe, ...] = PROBES,
                       log: Any = sys.stderr) -> dict[str, Any]:
    """Steps 1-3 of the module docstring; the summary (also written to team.json)."""
    from engine_c.rules import LEARNED_RULES_PATH
    from host_trainer.tools.export import atomic_write, export_safe

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [p.name for p in probes]
    if GATED not in names or len(set(names)) != len(names):
        raise ValueError(f"probe runs {names} must be distinct and include {GATED!r}")
    jobs = jobs if jobs is not None else max(1, min(len(probes), os.cpu_count() or 1))
    trained = train_probes(out, probes, jobs, log)
    guards = [out / n for n in names if n != GATED]
    data, summary = export_safe(out / GATED, guard=guards, **EXPORT_OPTIONS)
    command = (f"mirosot export {out / GATED} --safe "
               + " ".join(f"--guard {g}" for g in guards)
               + f" --t-min {EXPORT_OPTIONS['t_min']:g} --guard-t {EXPORT_OPTIONS['guard_t']:g}")
    text = learned_rules_text(summary, command.replace(str(out), "RUNS"))
    atomic_write(out / "team.bin", data)
    atomic_write(out / "learned.rules", text.encode())
    shipped = LEARNED_RULES_PATH.read_text() if LEARNED_RULES_PATH.is_file() else None
    summary["default_team"] = {
        "probe_runs": trained, "export": command, "learned_rules": str(out / "learned.rules"),
        "rules_changed": len(summary["safe"]["changes"]),
        "same_as_shipped": text == shipped, "installed": False}
    if install:
        summary["default_team"].update(install_learned_rules(text))
    atomic_write(out / "team.json", json.dumps(summary, sort_keys=True, indent=1).encode())
    return summary


def install_learned_rules(text: str) -> dict[str, Any]:
    """Write engine_c/data/learned.rules and the default.bin compiled from it."""
    from engine_c.make_default import DEFAULT_PATH, default_table_bytes
    from engine_c.rules import LEARNED_RULES_PATH, compile_rules, expert_text
    from host_trainer.tools.export import atomic_write

    compile_rules(text, base=compile_rules(expert_text()))  # RuleError before any write
    atomic_write(LEARNED_RULES_PATH, text.encode())
    data = default_table_bytes()
    atomic_write(DEFAULT_PATH, data)
    return {"installed": True, "default_bin": str(DEFAULT_PATH),
            "default_bin_sha256": hashlib.sha256(data).hexdigest()}
