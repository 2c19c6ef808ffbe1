"""`mirosot bench all`: every registered benchmark in one run, one JSON object.

Each bench runs as its own child process, exactly the command a user would type
(`python -m mirosot bench NAME --json ...`), so one bench's crash, hang or leftover
state cannot touch the others, and each entry's ``command`` is what reproduces it. A
failed bench is recorded with its exit code and the end of its stderr; the others still
run and the exit code is non-zero.

The combined object::

    {"command": ..., "date": ..., "machine": {...}, "quick": bool, "seconds": total,
     "benches": [names run, in order], "failed": {name: reason},
     "skipped": {name: reason},   # a long bench in a full run, or one with no quick size
     NAME: {"ok": bool, "command": str, "seconds": float, "exit_code": int,
            "record": {...the bench's own JSON...} | "error": str}, ...}

``--out DIR`` writes each bench's record as benchmarks/ keeps it: NAME.json (the bench's
JSON, byte for byte what `mirosot bench NAME --json > DIR/NAME.json` writes) and, for
the benches that render their own page (`--record`), NAME.md as well; plus DIR/all.json.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

# Arguments of a quick run: each bench at a smoke size (the whole set in 40 s on a quiet
# 2-core machine, 90 s loaded). A bench not listed runs with its own --quick if it has one,
# else it is skipped in a quick run (its defaults may take long).
QUICK_ARGS: dict[str, list[str]] = {
    "sim": ["--quick", "--repeats", "1"],
    "engine": ["--quick"],
    "train": ["--quick"],
    "skills": ["--runs", "3"],
    "bridge": ["--frames", "100"],
}
# Arguments of a full run, where the recorded run (benchmarks/NAME.md) is not the default.
FULL_ARGS: dict[str, list[str]] = {
    "skills": ["--runs", "100", "--seed", "0"],
}
# Benches whose full run is a training experiment rather than a measurement: a full
# `bench all` leaves them out unless --with-long or --only names them.
LONG: dict[str, str] = {
    "ablations": "trains and evaluates every ablation (about 40 min on 2 cores)",
}
# A few headline figures per bench for the human-readable summary (missing keys skipped).
HEADLINES: dict[str, list[str]] = {
    "sim": ["physics_frames_per_s", "match_frames_per_s"],
    "engine": ["fis_us_p50", "c_step_us_p99_compact", "c_step_us_p99_full"],
    "train": ["decision_steps_per_s"],
    "skills": ["scenarios"],
    "bridge": ["frame_latency_us_p50", "frame_latency_us_p99"],
}
# The project's records: a quick run must not replace them with smoke-size figures.
RECORDS_DIR = Path(__file__).resolve().parent.parent / "benchmarks"
QUICK_TIMEOUT_S = 600.0
FULL_TIMEOUT_S = 3600.0
STDERR_TAIL = 2000  # characters of a failed bench's stderr kept in the JSON


@dataclass
class Outcome:
    """What running one child command gave: its exit code and both output streams."""

    exit_code: int
    stdout: str
    stderr: str
    seconds: float


Runner = Callable[[list[str], float], Outcome]


@dataclass(frozen=True)
class Bench:
    """A registered `mirosot bench NAME` and the options it takes."""

    name: str
    quick_flag: bool = False  # takes --quick
    record_flag: bool = False  # takes --record DIR: writes DIR/NAME.json and DIR/NAME.md


def describe(name: str, parser: argparse.ArgumentParser) -> Bench:
    """Which of --quick / --record DIR the bench's parser takes (probed by parsing)."""
    def takes(argv: list[str], dest: str, expected: object) -> bool:
        try:
            ns, _ = parser.parse_known_args(argv)
        except SystemExit:  # a bench with required arguments: assume neither
            return False
        return getattr(ns, dest, None) == expected

    return Bench(name, takes(["--quick"], "quick", True),
                 takes(["--record", "DIR"], "record", "DIR"))


def run_child(argv: list[str], timeout_s: float) -> Outcome:
    """Run argv; a timeout is an outcome (exit code -9), not an exception."""
    start = time.perf_counter()
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s,
                              check=False)
        code, out, err = done.returncode, done.stdout, done.stderr
    except subprocess.TimeoutExpired as exc:
        def text(part: bytes | str | None) -> str:
            return part.decode(errors="replace") if isinstance(part, bytes) else part or ""
        code, out = -9, text(exc.stdout)
        err = text(exc.stderr) + f"\ntimed out after {timeout_s:.0f} s"
    except OSError as exc:
        code, out, err = 127, "", f"could not start {argv[0]}: {exc}"
    return Outcome(code, out, err, time.perf_counter() - start)


def _version(argv: list[str]) -> str | None:
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return (done.stdout.strip() or None) if done.returncode == 0 else None


def machine() -> dict[str, Any]:
    """The machine the figures come from; load average, since the build VM is shared."""
    try:
        numpy_version: str | None = metadata.version("numpy")
    except metadata.PackageNotFoundError:
        numpy_version = None
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    from sim.bench import cpu_model  # here, not at import: a match computer may lack sim

    return {
        "cpu_model": cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "gcc": _version([os.environ.get("CC", "gcc"), "-dumpfullversion", "-dumpversion"]),
        "numpy": numpy_version,
        "platform": platform.platform(),
        "load_average_1min_at_start": None if load is None else round(load[0], 2),
    }


def skip_reason(bench: Bench, quick: bool, with_long: bool) -> str | None:
    """Why this run leaves the bench out, or None to run it."""
    if quick and bench.name not in QUICK_ARGS and not bench.quick_flag:
        return "no quick size (no --quick option and none in mirosot/bench_all.py QUICK_ARGS)"
    if not quick and not with_long and bench.name in LONG:
        return f"long: {LONG[bench.name]}; run with --with-long or --only {bench.name}"
    return None


def bench_argv(bench: Bench, quick: bool, out: Path | None) -> list[str]:
    """The `mirosot bench NAME ...` arguments for one bench of this run."""
    if quick:
        size = QUICK_ARGS.get(bench.name, ["--quick"] if bench.quick_flag else [])
    else:
        size = FULL_ARGS.get(bench.name, [])
    args = ["bench", bench.name, "--json", *size]
    if out is not None and bench.record_flag:
        args += ["--record", str(out)]
    return args


def _parse_record(stdout: str) -> dict[str, Any] | list[Any]:
    """The bench's JSON: all of stdout, or else its last non-empty line."""
    try:
        return json.loads(stdout)
    except json.JSONDecodeError:
        lines = [line for line in stdout.splitlines() if line.strip()]
        if not lines:
            raise ValueError("no JSON on stdout") from None
        try:
            return json.loads(lines[-1])
        except json.JSONDecodeError as err:
            raise ValueError(f"stdout is not JSON ({err})") from None


def _tail(text: str) -> str:
    text = text.strip()
    return text if len(text) <= STDERR_TAIL else "..." + text[-STDERR_TAIL:]


def run_one(bench: Bench, quick: bool, out: Path | None, runner: Runner,
            timeout_s: float) -> dict[str, Any]:
    """One bench's entry of the combined object (writes DIR/NAME.json when asked)."""
    args = bench_argv(bench, quick, out)
    outcome = runner([sys.executable, "-m", "mirosot", *args], timeout_s)
    entry: dict[str, Any] = {"command": "mirosot " + " ".join(args),
                             "seconds": round(outcome.seconds, 2),
                             "exit_code": outcome.exit_code}
    error = None
    try:
        entry["record"] = _parse_record(outcome.stdout)
    except ValueError as err:
        error = str(err)
    if outcome.exit_code != 0:
        error = f"exit code {outcome.exit_code}" + (f"; {error}" if error else "")
    entry["ok"] = error is None
    if error is not None:
        stderr = _tail(outcome.stderr)
        entry["error"] = error + (f": {stderr}" if stderr else "")
    elif out is not None and not bench.record_flag:
        out.mkdir(parents=True, exist_ok=True)
        text = outcome.stdout if outcome.stdout.endswith("\n") else outcome.stdout + "\n"
        (out / f"{bench.name}.json").write_text(text)
    return entry


def run_all(benches: Sequence[Bench], quick: bool = False, out: Path | None = None,
            command: str = "mirosot bench all --json", runner: Runner | None = None,
            timeout_s: float | None = None, with_long: bool = False,
            progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the benches in turn (those not skipped); the combined, JSON-ready object."""
    runner = run_child if runner is None else runner
    if timeout_s is None:
        timeout_s = QUICK_TIMEOUT_S if quick else FULL_TIMEOUT_S
    result: dict[str, Any] = {
        "command": command,
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "quick": quick,
    }
    skipped = {b.name: r for b in benches if (r := skip_reason(b, quick, with_long))}
    ran = [b for b in benches if b.name not in skipped]
    result["benches"] = [b.name for b in ran]
    failed: dict[str, str] = {}
    start = time.perf_counter()
    for bench in ran:
        if progress is not None:
            progress(f"bench {bench.name} ...")
        entry = run_one(bench, quick, out, runner, timeout_s)
        result[bench.name] = entry
        if not entry["ok"]:
            failed[bench.name] = entry["error"]
        if progress is not None:
            progress(f"bench {bench.name}: {'ok' if entry['ok'] else 'FAILED'} "
                     f"in {entry['seconds']:.1f} s")
    result["failed"] = failed
    result["skipped"] = skipped
    result["seconds"] = round(time.perf_counter() - start, 2)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "all.json").write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    return result


def _short(value: Any) -> str:
    """A figure for the summary line: floats to 4 significant digits, dicts flattened."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_short(v)}" for k, v in value.items()) + "}"
    return str(value)


def _headline(name: str, record: Any) -> str:
    if not isinstance(record, dict):
        return ""
    parts = []
    for key in HEADLINES.get(name, []):
        value = record.get(key)
        if key == "scenarios" and isinstance(value, dict):
            parts += [f"{n} {s.get('success_rate', float('nan')):.0%}" for n, s in value.items()
                      if isinstance(s, dict)]
        elif value is not None:
            parts.append(f"{key} {_short(value)}")
    return ", ".join(parts)


def summary(result: dict[str, Any]) -> str:
    """A few lines for a terminal: each bench's status, time and headline figures."""
    lines = [f"{result['command']}  ({result['date']}, {result['machine']['cpu_model']}, "
             f"{result['machine']['cores']} cores, load "
             f"{result['machine']['load_average_1min_at_start']})"]
    for name in result["benches"]:
        entry = result[name]
        status = "ok" if entry["ok"] else "FAILED"
        detail = _headline(name, entry.get("record")) if entry["ok"] else entry["error"]
        lines.append(f"{name:<10} {status:<6} {entry['seconds']:>8.1f} s  {detail}")
    for name, reason in result["skipped"].items():
        lines.append(f"{name:<10} {'skip':<6} {'':>10}  {reason}")
    lines.append(f"total {result['seconds']:.1f} s; "
                 + (f"failed: {', '.join(result['failed'])}" if result["failed"] else "all ok"))
    return "\n".join(lines)


def register(bench: Any, registered: dict[str, argparse.ArgumentParser]) -> None:
    """Add `mirosot bench all`; `registered` = the bench verbs of this install (name ->
    parser, in the order of `mirosot bench --help`)."""
    p = bench.add_parser("all", help="run every benchmark; one JSON object keyed by bench")
    p.add_argument("--json", action="store_true", help="print only the JSON object")
    p.add_argument("--quick", action="store_true",
                   help="each bench at a small size (a smoke run: 40 s quiet, 90 s loaded)")
    p.add_argument("--out", type=Path, metavar="DIR", default=None,
                   help="write each bench's record as benchmarks/ keeps it (NAME.json; "
                        "skills and train also regenerate NAME.md) and DIR/all.json")
    p.add_argument("--only", default=None,
                   help="comma-separated bench names (default: every registered one)")
    p.add_argument("--with-long", action="store_true",
                   help="a full run includes the long benches too: " + ", ".join(LONG))
    p.add_argument("--timeout-s", type=float, default=None,
                   help=f"per-bench time limit (default {QUICK_TIMEOUT_S:.0f} s quick, "
                        f"{FULL_TIMEOUT_S:.0f} s full)")
    benches = tuple(describe(name, parser) for name, parser in registered.items())
    p.set_defaults(func=_bench_all, registered=benches)


def _bench_all(args: argparse.Namespace) -> int:
    benches: list[Bench] = list(args.registered)
    with_long = args.with_long
    if args.only is not None:
        by_name = {b.name: b for b in benches}
        wanted = [n for n in args.only.split(",") if n]
        unknown = [n for n in wanted if n not in by_name]
        if unknown or not wanted:
            print(f"mirosot bench all: unknown bench {', '.join(unknown) or '(none given)'}; "
                  f"registered: {', '.join(by_name)}", file=sys.stderr)
            return 2
        benches, with_long = [by_name[n] for n in wanted], True
    if args.quick and args.out is not None and args.out.resolve() == RECORDS_DIR:
        print(f"mirosot bench all: --quick would replace the records in {RECORDS_DIR} with "
              "smoke-size figures; give another --out DIR", file=sys.stderr)
        return 2
    if args.timeout_s is not None and not args.timeout_s > 0:
        print("mirosot bench all: --timeout-s must be positive", file=sys.stderr)
        return 2
    command = "mirosot bench all" + "".join(
        f" {flag}" for flag, on in (("--json", args.json), ("--quick", args.quick),
                                    ("--with-long", args.with_long)) if on)
    for flag, value in (("--out", args.out), ("--only", args.only),
                        ("--timeout-s", args.timeout_s)):
        if value is not None:
            command += f" {flag} {value}"
    progress = None if args.json else (lambda line: print(line, file=sys.stderr, flush=True))
    result = run_all(benches, quick=args.quick, out=args.out, command=command,
                     timeout_s=args.timeout_s, with_long=with_long, progress=progress)
    print(json.dumps(result, sort_keys=True) if args.json else summary(result))
    return 1 if result["failed"] else 0
