"""Quantisation report: how often the fixed-point engine decides as the float policy.

Over recorded evaluation states (every decision the C engine took in evaluation
matches, `EngineTeam(record_decisions=True)`): the engine's action for each field
player with a decision, against `FloatPolicy.decide` on the same state variables
(the engine's own s1..s6, so only the decision - PNN, marginalisation, rule
strengths, Eq 15/26 or q-max - is compared, not the features). The aim is >= 99 %.

`python -m host_trainer.quantize_report --tables team.bin [--run runs/NAME [--compact]]
--opponent tier1 --matches 2 --seconds 60 --seed 0 --out quantize.json` prints the
report and writes it as JSON. With `--run` the float policy is the checkpoint's (float
q before quantisation); otherwise the float reading of the table itself.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from host_trainer.evaluation.float_policy import FloatPolicy
from sim.engine_team import DecisionLog, decided_pairs, joined_arrays

AIM = 0.99


def agreement_report(policy: FloatPolicy, logs: list[DecisionLog]) -> dict[str, Any]:
    """Float vs fixed over the logs' decisions (field players that decided):

    - agreement: the float policy end to end (float PNN posteriors, then the policy);
    - agreement_given_posteriors: the float policy fed the engine's own PNN posteriors,
      i.e. the rule strengths, marginalisation (Eq 12-13) and selection (Eq 15/26 or
      q-max) alone;
    - prediction_agreement: the float PNN's most probable action vs the engine's;
    - posterior_error: quantiles of max_K |P_float - P_engine| per decision.
    """
    a = joined_arrays(logs)
    s, fixed, engine_post = a["states"], a["actions"], a["posteriors"]
    mask = decided_pairs(a)
    n = int(mask.sum())
    if n == 0:
        return {"decisions": 0, "agree": 0, "agreement": None,
                "agreement_given_posteriors": None, "prediction_agreement": None,
                "posterior_error": None, "aim": AIM, "met": False}
    float_actions = policy.decide(s)
    agree = int((float_actions[mask] == fixed[mask]).sum())
    out: dict[str, Any] = {"decisions": n, "agree": agree, "agreement": agree / n,
                           "aim": AIM, "met": agree / n >= AIM}
    uses_pnn = policy.q is not None and policy.n_joint_teammates > 0
    if uses_pnn:
        given = policy.decide(s, engine_post)
        out["agreement_given_posteriors"] = float((given[mask] == fixed[mask]).mean())
        float_post = policy.posteriors(s)
        out["prediction_agreement"] = float(
            (np.argmax(float_post, -1)[mask] == np.argmax(engine_post, -1)[mask]).mean())
        err = np.abs(float_post - engine_post).max(axis=-1)[mask]
        out["posterior_error"] = {q: float(np.quantile(err, v)) for q, v in
                                  (("p50", 0.5), ("p90", 0.9), ("p99", 0.99), ("max", 1.0))}
    else:  # the engine runs no PNN for this table: the policy stage is everything
        out["agreement_given_posteriors"] = out["agreement"]
        out["prediction_agreement"] = None
        out["posterior_error"] = None
    confusion = np.zeros((6, 6), dtype=np.int64)
    np.add.at(confusion, (float_actions[mask] - 1, fixed[mask] - 1), 1)
    out["confusion"] = confusion.tolist()
    out["confusion_axes"] = "rows: float policy action 1..6, columns: engine action 1..6"
    return out


def run_report(tables: bytes, policy: FloatPolicy, opponents: list[str], matches: int,
               seed: int, seconds: float | None) -> dict[str, Any]:
    """Play evaluation matches with the engine and compare every decision."""
    from host_trainer.evaluation.evaluate import play_evaluation

    logs = [play_evaluation(tables, o, matches, seed, seconds).log for o in opponents]
    report = agreement_report(policy, logs)
    report.update({"tables_sha256": hashlib.sha256(tables).hexdigest(), "opponents": opponents,
                   "matches": matches, "seed": seed, "seconds": seconds})
    return report


def format_report(report: dict[str, Any]) -> str:
    rate = report["agreement"]
    text = "no decisions recorded" if rate is None else f"{100.0 * rate:.2f} %"
    given = report.get("agreement_given_posteriors")
    extra = "" if given is None else (
        f"; given the engine's PNN posteriors {100.0 * given:.2f} %")
    return (f"fixed-point engine vs float policy: {report['agree']}/{report['decisions']} "
            f"decisions agree ({text}){extra}; aim {100 * AIM:.0f} %: "
            f"{'met' if report['met'] else 'NOT met'}")


def main(argv: list[str] | None = None) -> int:
    from engine_c.tables import TableError
    from host_trainer.evaluation.evaluate import resolve_opponents, resolve_tables

    p = argparse.ArgumentParser(prog="python -m host_trainer.quantize_report")
    p.add_argument("--tables", required=True, help="table file, 'default' or 'expert'")
    p.add_argument("--run", help="run directory: compare with its float checkpoint policy")
    p.add_argument("--compact", action="store_true", help="the run was exported --compact")
    p.add_argument("--opponent", default="tier1")
    p.add_argument("--matches", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--out", help="JSON file to write")
    args = p.parse_args(argv)
    try:
        tables = resolve_tables(args.tables)
        policy = (FloatPolicy.from_run(args.run, compact=args.compact) if args.run
                  else FloatPolicy.from_tables(tables))
        report = run_report(tables, policy, resolve_opponents(args.opponent), args.matches,
                            args.seed, args.seconds)
    except (ValueError, TableError, OSError) as err:
        print(f"quantize_report: {err}", file=sys.stderr)
        return 2
    print(format_report(report))
    if args.out:
        Path(args.out).write_text(json.dumps(report, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
