"""Quantisation report: how often the fixed-point engine decides as the float policy.

Over recorded evaluation states (every decision the C engine took in evaluation
matches, `EngineTeam(record_decisions=True)`): the engine's action for each field
player with a decision, against `FloatPolicy.decide` on the same state variables
(the engine's own s1..s6, so only the decision - PNN, marginalisation, rule
strengths, Eq 15/26 or q-max - is compared, not the features). The aim is >= 99 %.

Two commands write it: `mirosot eval --tables team.bin ... --quantize-report FILE.json`
(the float reading of the table itself, `FloatPolicy.from_tables`) and `mirosot report`
(`quantize.json`: the run's float checkpoint policy, q before quantisation, against the
exported tables; host_trainer.tools.export.float_policy gives that policy for any run
directory).
"""

from __future__ import annotations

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


def format_report(report: dict[str, Any]) -> str:
    rate = report["agreement"]
    text = "no decisions recorded" if rate is None else f"{100.0 * rate:.2f} %"
    given = report.get("agreement_given_posteriors")
    extra = "" if given is None else (
        f"; given the engine's PNN posteriors {100.0 * given:.2f} %")
    return (f"fixed-point engine vs float policy: {report['agree']}/{report['decisions']} "
            f"decisions agree ({text}){extra}; aim {100 * AIM:.0f} %: "
            f"{'met' if report['met'] else 'NOT met'}")
