"""Which decisions did learning change? Learned teams against a reference team, state by state.

The reference team (normally the expert rule base, the learner's warm start) plays
evaluation matches with the C engine, every decision recorded (its own state variables
s1..s6 of each field player). Each learned table then decides, as its float policy
(`FloatPolicy.from_tables`, the engine's decision within quantisation: see
quantize_report), on the same states. The report says per table how often it decides
differently and as what (a 6 x 6 confusion matrix), and per pair of tables how often both
deviate - and deviate to the same action - against the rate two independent deviations
would coincide by chance.

That separates two explanations of a learned team that plays worse than its warm start:
deviations that differ from one training seed to the next are estimation noise;
deviations that recur across seeds are what the learning systematically prefers (for
the objective it is given), and more training does not remove them.

`python -m studies.policy_diff.policy_diff --reference expert TABLE... [--opponent tier4,expert]
[--matches 4] [--seconds 120] [--seed 0] [--json OUT]`
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from host_trainer.evaluation.float_policy import FloatPolicy
from host_trainer.training.train import ACTION_NAMES
from sim.engine_team import decided_pairs, joined_arrays


def deviation_report(reference: np.ndarray, decided: dict[str, np.ndarray]) -> dict[str, Any]:
    """reference (N,) action numbers 1..6; decided: name -> (N,) each table's actions on
    the same states."""
    n = int(reference.shape[0])
    tables: dict[str, Any] = {}
    for name, acts in decided.items():
        if acts.shape != reference.shape:
            raise ValueError(f"{name}: {acts.shape[0]} decisions, the reference has {n}")
        confusion = np.zeros((6, 6), dtype=np.int64)
        np.add.at(confusion, (acts - 1, reference - 1), 1)
        tables[name] = {"deviation": float((acts != reference).mean()) if n else None,
                        "confusion": confusion.tolist()}
    pairs = []
    for a, b in itertools.combinations(decided, 2):
        da, db = decided[a] != reference, decided[b] != reference
        both = da & db
        pairs.append({"tables": [a, b],
                      "both_deviate": float(both.mean()) if n else None,
                      "both_deviate_by_chance": float(da.mean() * db.mean()) if n else None,
                      "same_deviation": float((both & (decided[a] == decided[b])).mean())
                      if n else None})
    return {"decisions": n, "tables": tables, "pairs": pairs,
            "confusion_axes": "rows: table's action 1..6, columns: reference action 1..6",
            "actions": list(ACTION_NAMES)}


def compare(reference_tables: bytes, tables: dict[str, bytes], opponents: list[str],
            matches: int, seed: int, seconds: float | None) -> dict[str, Any]:
    """Play the reference team against each opponent, then every table decides on its states."""
    from host_trainer.evaluation.evaluate import play_evaluation

    logs = [play_evaluation(reference_tables, o, matches, seed, seconds).log for o in opponents]
    a = joined_arrays(logs)
    mask = decided_pairs(a)
    decided = {name: FloatPolicy.from_tables(data).decide(a["states"])[mask]
               for name, data in tables.items()}
    report = deviation_report(a["actions"][mask], decided)
    report.update({"opponents": opponents, "matches": matches, "seed": seed,
                   "seconds": seconds})
    return report


def format_report(report: dict[str, Any]) -> str:
    lines = [f"{report['decisions']} reference decisions"]
    names = [a[:9] for a in report["actions"]]  # rows and columns of the confusion
    for name, t in report["tables"].items():
        dev = t["deviation"]
        lines.append(f"\n{name}: decides differently on "
                     f"{'-' if dev is None else f'{100 * dev:.1f} %'} of them")
        lines.append("table / reference " + "".join(f"{n:>10s}" for n in names))
        for i, row in enumerate(t["confusion"]):
            lines.append(f"{names[i]:18s}" + "".join(f"{v:10d}" for v in row))
    for p in report["pairs"]:
        if p["both_deviate"] is None:
            continue
        lines.append(f"{p['tables'][0]} & {p['tables'][1]}: both deviate "
                     f"{100 * p['both_deviate']:.1f} % (by chance "
                     f"{100 * p['both_deviate_by_chance']:.1f} %), to the same action "
                     f"{100 * p['same_deviation']:.1f} %")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from host_trainer.evaluation.evaluate import resolve_opponents, resolve_tables

    ap = argparse.ArgumentParser(prog="python -m studies.policy_diff.policy_diff",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("tables", nargs="+", help="learned team.bin files")
    ap.add_argument("--reference", default="expert",
                    help="the team that plays: team.bin, 'expert' (the expert rules, the "
                         "learner's warm start) or 'default' (the shipped team)")
    ap.add_argument("--opponent", default="tier4,expert")
    ap.add_argument("--matches", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", metavar="OUT", help="also write the report as JSON")
    args = ap.parse_args(argv)
    try:
        reference = resolve_tables(args.reference)
        tables = {t: resolve_tables(t) for t in args.tables}
        report = compare(reference, tables, resolve_opponents(args.opponent), args.matches,
                         args.seed, args.seconds)
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(format_report(report))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
