"""Does the training reward rank a rule change as the goals do? (study script)

    python -m studies.reward_study.reward_study --change 255:shoot,336:shoot,417:shoot
        [--opponent tier4] [--trials 20] [--config host_trainer/configs/default.toml]
        [--json OUT]

Two teams play the same training trials (same world, vision and opponent seeds, same
generator, `cfg.matches` matches of `cfg.trial_seconds` each): the expert rule base, and
the expert rule base with the named rules' consequents changed. Both play as the
learner's warm start does (each rule's consequent at q 0, every other action at -1000,
q-max: the expert team's fuzzy vote), with no learning (learning rate 0) and no
exploration. Per trial: the goals, the mean reward per decision that Eq 17 would learn
from (Eq 27-33 assigned by Eq 35) and its five terms (team terms, before Eq 35). The
paired differences over the trials, with their standard errors, say whether the
training reward prefers the change where the goals do not (then the reward is what to
fix), or not (then the learning's estimate is).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from host_trainer.method.config import TIERS, TrainConfig
from host_trainer.method.rewards import TERM_NAMES
from host_trainer.training.train import ACTION_NAMES as ACTIONS

DEFAULT_CONFIG = (Path(__file__).resolve().parents[2] / "host_trainer" / "configs"
                  / "default.toml")
NO_EXPLORATION = 1e-9
"""Eq 14's temperature for the study: the -1000 gap makes every draw the greedy vote."""


def parse_changes(text: str) -> dict[int, int]:
    """'255:shoot,336:1' -> {255: 1, 336: 1} (rule 0..728, action by name or number 1..6)."""
    out: dict[int, int] = {}
    for item in filter(None, (p.strip() for p in text.split(","))):
        rule_s, sep, action_s = item.partition(":")
        if not sep:
            raise ValueError(f"change {item!r} is not RULE:ACTION")
        try:
            rule = int(rule_s)
        except ValueError:
            raise ValueError(f"rule {rule_s!r} is not an integer") from None
        if not 0 <= rule <= 728:
            raise ValueError(f"rule {rule} is outside 0..728")
        name = action_s.strip().lower()
        if name in ACTIONS:
            action = ACTIONS.index(name) + 1
        elif name.isdigit() and 1 <= int(name) <= 6:
            action = int(name)
        else:
            raise ValueError(f"action {action_s!r} is not one of {ACTIONS} or 1..6")
        out[rule] = action
    if not out:
        raise ValueError("no change given")
    return out


def study_config(cfg: TrainConfig) -> TrainConfig:
    """The config's trial shape and rewards with the fixed expert-vote policy."""
    data = cfg.to_dict()
    data.update(initial_policy="expert", initial_q=-1000.0, initial_expert_q=0.0,
                selection="qmax", explore_hold=1, warm_start_trials=0, workers=1)
    return TrainConfig.from_dict(data)


def play_arm(cfg: TrainConfig, consequents: np.ndarray, opponent: str,
             trials: int) -> list[dict[str, Any]]:
    """One team's per-trial numbers over trials 0..trials-1 of cfg.seed."""
    import engine_c
    from host_trainer.training.rollout import Learner, run_trial, warm_start_expert
    from host_trainer.training.train import trial_seeds

    learner = Learner(cfg)
    learner.fq.q[:] = cfg.initial_q
    warm_start_expert(learner.fq.q, consequents, cfg.initial_expert_q)
    engine = engine_c.Engine()
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([cfg.seed, 1 << 20])))
    rows = []
    for t in range(trials):
        st = run_trial(learner, engine, opponent, trial_seeds(cfg.seed, t), 0.0,
                       NO_EXPLORATION, rng)
        n = max(st.decisions, 1)
        row = {"goals_for": st.goals_for, "goals_against": st.goals_against,
               "goal_diff": st.goals_for - st.goals_against, "decisions": st.decisions,
               "reward_per_decision": st.reward_sum / n}
        row.update({f"reward_{name}": total / n
                    for name, total in zip(TERM_NAMES, st.reward_terms, strict=True)})
        rows.append(row)
    return rows


def paired(base: list[dict[str, Any]], changed: list[dict[str, Any]]) -> dict[str, Any]:
    """Per key: both arms' means over trials, and the mean and standard error of the
    per-trial difference (changed - base)."""
    out: dict[str, Any] = {}
    for key in base[0]:
        a = np.array([r[key] for r in base], dtype=np.float64)
        b = np.array([r[key] for r in changed], dtype=np.float64)
        d = b - a
        se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else float("nan")
        out[key] = {"base": float(a.mean()), "changed": float(b.mean()),
                    "difference": float(d.mean()), "difference_se": se}
    return out


def run_study(cfg: TrainConfig, changes: dict[int, int], opponent: str,
              trials: int) -> dict[str, Any]:
    from sim.engine_team import expert_consequents

    cfg = study_config(cfg)
    base_cons = expert_consequents()
    changed_cons = base_cons.copy()
    for rule, action in changes.items():
        changed_cons[rule] = action
    base = play_arm(cfg, base_cons, opponent, trials)
    changed = play_arm(cfg, changed_cons, opponent, trials)
    return {"opponent": opponent, "trials": trials, "matches_per_trial": cfg.matches,
            "trial_seconds": cfg.trial_seconds, "seed": cfg.seed,
            "changes": {str(r): ACTIONS[a - 1] for r, a in sorted(changes.items())},
            "expert_consequents": {str(r): ACTIONS[int(base_cons[r]) - 1] for r in sorted(changes)},
            "paired": paired(base, changed), "base_trials": base, "changed_trials": changed}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.reward_study.reward_study",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--change", required=True, help="RULE:ACTION[,RULE:ACTION...]")
    ap.add_argument("--opponent", default="tier4", help="a curriculum opponent (tier1..4, expert)")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--config", default=str(DEFAULT_CONFIG), help="trial shape and rewards")
    ap.add_argument("--json", help="write the whole result here")
    args = ap.parse_args(argv)
    try:
        changes = parse_changes(args.change)
        if args.trials < 2:
            raise ValueError("--trials must be >= 2 (a standard error needs two)")
        cfg = TrainConfig.from_toml(args.config)
        if args.opponent not in (*TIERS, "expert"):
            raise ValueError(f"opponent {args.opponent!r} is not tier1..tier4 or expert")
        result = run_study(cfg, changes, args.opponent, args.trials)
    except ValueError as err:
        print(f"reward_study: {err}", file=sys.stderr)
        return 2
    for key, v in result["paired"].items():
        print(f"{key:32s} base {v['base']:+9.4f}  changed {v['changed']:+9.4f}  "
              f"difference {v['difference']:+9.4f} +- {v['difference_se']:.4f}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
