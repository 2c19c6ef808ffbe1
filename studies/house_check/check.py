"""Behaviour fingerprint of the trainer, before and after a refactor (issue 20).

Runs, through the `mirosot` CLI only (so the script does not depend on module paths), a
short training with one process and with two workers, the expert warm start, a
paper-like run (three teammates, Eq 26, self-play) and a short probe run, every export
form, `mirosot eval --json` with its quantisation report and `mirosot report`, all at
fixed seeds, and writes the sha256 of each q array, checkpoint array, table file and
JSON result to a record. Two records of the same code base compare equal key for key;
a refactor that keeps behaviour keeps every hash.

    python studies/house_check/check.py --out /tmp/house --record studies/house_check/before.json
    python studies/house_check/check.py --out /tmp/house --record studies/house_check/after.json
    cd studies/house_check && python check.py --compare before.json after.json

About 4 minutes on one loaded core of the 2-core machine.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "host_trainer" / "configs"
# fields of a JSON result that measure the machine, not the behaviour
TIMING_KEYS = {"wall_seconds", "seconds_wall", "elapsed", "elapsed_s", "date", "machine",
               "frames_per_second", "matches_per_second", "python", "command"}

SMALL = {"trials": 4, "matches": 8, "trial_seconds": 5.0, "eval_period": 2,
         "checkpoint_period": 2, "promote_min_trials": 1}
RUNS = {  # name: (config file, overrides)
    "quick_w1": ("quick.toml", {**SMALL, "workers": 1}),
    "quick_w2": ("quick.toml", {**SMALL, "workers": 2}),
    "probe": ("probe.toml", {**SMALL, "trials": 2, "workers": 1}),
    # the paper's evaluation protocol (48072f9): C-engine games at every evaluation period
    "eval_games_w2": ("quick.toml", {**SMALL, "workers": 2, "eval_games": 2,
                                     "eval_game_seconds": 5.0}),
    "expert_warm": ("default.toml", {**SMALL, "warm_start_trials": 2, "curriculum": ["tier2"]}),
    "paper_selfplay": ("default.toml", {
        **SMALL, "initial_policy": "zero", "initial_q": 0.0, "warm_start_trials": 0,
        "n_joint_teammates": 3, "selection": "eq26", "matches": 4, "workers": 2,
        "curriculum": ["tier1", "self"], "selfplay_period": 1, "promote_win_rate": 0.0}),
}


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def toml_line(key: str, value: object) -> str:
    if isinstance(value, str):
        return f'{key} = "{value}"'
    if isinstance(value, bool):
        return f"{key} = {str(value).lower()}"
    if isinstance(value, list):
        return f"{key} = [{', '.join(json.dumps(v) for v in value)}]"
    return f"{key} = {value!r}"


def write_config(base: str, overrides: dict[str, object], path: Path) -> None:
    cfg = tomllib.loads((CONFIGS / base).read_text())
    cfg.update(overrides)
    path.write_text("\n".join(toml_line(k, v) for k, v in cfg.items()) + "\n")


def mirosot(*args: str) -> str:
    cmd = [sys.executable, "-m", "mirosot", *args]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stdout}\n{done.stderr}")
    return done.stdout


def strip_timing(value: object) -> object:
    if isinstance(value, dict):
        return {k: strip_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [strip_timing(v) for v in value]
    return value


def json_hash(text: str) -> str:
    return sha(json.dumps(strip_timing(json.loads(text)), sort_keys=True).encode())


def checkpoint_hashes(run: Path) -> dict[str, str]:
    with np.load(run / "checkpoint.npz") as arrays:
        return {f"array:{k}": sha(np.ascontiguousarray(arrays[k]).tobytes()
                                  + str(arrays[k].dtype).encode() + str(arrays[k].shape).encode())
                for k in sorted(arrays.files)}


def fingerprint(out: Path) -> dict[str, object]:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    record: dict[str, object] = {}
    times: dict[str, float] = {}
    for name, (base, overrides) in RUNS.items():
        t0 = time.perf_counter()
        cfg = out / f"{name}.toml"
        write_config(base, overrides, cfg)
        run = out / name
        mirosot("train", "--config", str(cfg), "--out", str(run), "--no-progress")
        record[f"{name}/checkpoint"] = checkpoint_hashes(run)
        metrics = run / "metrics.json"
        if metrics.exists():
            record[f"{name}/metrics.json"] = json_hash(metrics.read_text())
        times[f"train {name}"] = round(time.perf_counter() - t0, 1)
    quick = out / "quick_w1"
    forms = {"full": [], "compact": ["--compact"], "vote": ["--vote"],
             "raw_q": ["--raw-q"]}
    for form, flags in forms.items():
        table = out / f"{form}.bin"
        mirosot("export", str(quick), "--out", str(table), *flags)
        record[f"export/{form}.bin"] = sha(table.read_bytes())
    c_src = out / "full.c"
    mirosot("export", str(quick), "--out", str(out / "full_c.bin"), "--c-source", str(c_src))
    record["export/full.c"] = sha(c_src.read_bytes())
    safe = out / "safe.bin"
    mirosot("export", str(out / "probe"), "--safe", "--out", str(safe))
    record["export/safe.bin"] = sha(safe.read_bytes())
    t0 = time.perf_counter()
    quant = out / "quantize.json"
    text = mirosot("eval", "--tables", str(out / "full.bin"), "--opponent", "all",
                   "--matches", "2", "--seconds", "10", "--seed", "7", "--workers", "2",
                   "--json", "--quantize-report", str(quant))
    record["eval/full.json"] = json_hash(text)
    record["eval/quantize.json"] = json_hash(quant.read_text())
    text = mirosot("eval", "--tables", "default", "--opponent", "tier2,expert",
                   "--matches", "2", "--seconds", "10", "--seed", "3", "--workers", "1", "--json")
    record["eval/default.json"] = json_hash(text)
    times["eval"] = round(time.perf_counter() - t0, 1)
    t0 = time.perf_counter()
    report = out / "report"
    mirosot("report", str(quick), "--out", str(report), "--matches", "2", "--seconds", "10",
            "--references", "tier1")
    for name in ("eval.json", "references.json", "quantize.json", "team.bin"):
        data = (report / name).read_bytes()
        record[f"report/{name}"] = json_hash(data.decode()) if name.endswith(".json") else sha(data)
    times["report"] = round(time.perf_counter() - t0, 1)
    return {"hashes": record, "seconds": times}


def compare(a: Path, b: Path) -> int:
    ha = json.loads(a.read_text())["hashes"]
    hb = json.loads(b.read_text())["hashes"]
    differ = [k for k in sorted(set(ha) | set(hb)) if ha.get(k) != hb.get(k)]
    for k in differ:
        print(f"DIFFERS {k}: {ha.get(k)} != {hb.get(k)}")
    print(f"{len(set(ha) | set(hb)) - len(differ)} of {len(set(ha) | set(hb))} entries identical")
    return 1 if differ else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/house_check"))
    ap.add_argument("--record", type=Path)
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"))
    args = ap.parse_args()
    if args.compare:
        return compare(*args.compare)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    result = {"commit": commit, **fingerprint(args.out)}
    text = json.dumps(result, indent=1, sort_keys=True)
    if args.record:
        args.record.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
