"""Write engine_c/data/default.bin, the shipped default tables: the expert rule base
(data/expert.rules) with the learned changes of data/learned.rules written over it.

Run from the repo root: ``.venv/bin/python -m engine_c.make_default``.
data/learned.rules is written by ``mirosot default-team --install``
(host_trainer/tools/default_team.py, docs/training.md "The shipped default team"); this
module only compiles it, so the firmware build needs no trainer.

The consequents go in as one-hot q values (q_j[a] = 1 for the rule's action, else 0)
with selection_mode 1 (q-max): the engine then picks the action with the largest
summed firing strength, a fuzzy vote of the rules. Eq 26's nearest action to the
weighted mean of the action numbers would turn a blend of "intercept" (4) and "mark"
(6) into "clear" (5), which is no rule's choice. No PNN samples (the PNN answers with
uniform posteriors, pnn.h; with no joint teammates it is not consulted).

``expert_table_bytes()`` is the expert rule base alone: the expert opponent and the
baseline the trainer's warm start and safe export compare with.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine_c.rules import compile_rules, expert_text, learned_text
from engine_c.tables import build_tables

DEFAULT_PATH = Path(__file__).resolve().parent / "data" / "default.bin"


def one_hot_votes(consequents: np.ndarray) -> np.ndarray:
    """(729, 6) q values that make q-max a fuzzy vote of the rules' consequents (1..6)."""
    consequents = np.asarray(consequents)
    votes = np.zeros((consequents.size, 6))
    votes[np.arange(consequents.size), consequents - 1] = 1.0
    return votes


def vote_table_bytes(consequents: np.ndarray) -> bytes:
    """Tables that play `consequents` (729 actions 1..6) as the expert rules are played."""
    consequents = np.asarray(consequents)
    return build_tables(consequents, q_values=one_hot_votes(consequents),
                        params={"selection_mode": 1.0})


def expert_consequents() -> np.ndarray:
    """(729,) the expert rule base's actions."""
    return np.asarray(compile_rules(expert_text()))


def default_consequents(expert: np.ndarray | None = None) -> np.ndarray:
    """(729,) the shipped team's actions: learned.rules written over the expert rules
    (`expert`, if already compiled)."""
    base = expert_consequents() if expert is None else expert
    return np.asarray(compile_rules(learned_text(), base=base))


def learned_changes() -> list[tuple[int, int, int]]:
    """(rule, expert action, shipped action) of every rule learned.rules changes."""
    expert = expert_consequents()
    shipped = default_consequents(expert)
    return [(int(j), int(expert[j]), int(shipped[j])) for j in np.flatnonzero(expert != shipped)]


def expert_table_bytes() -> bytes:
    return vote_table_bytes(expert_consequents())


def default_table_bytes() -> bytes:
    return vote_table_bytes(default_consequents())


def main() -> int:
    data = default_table_bytes()
    DEFAULT_PATH.write_bytes(data)
    print(f"wrote {DEFAULT_PATH} ({len(data)} bytes, {len(learned_changes())} rules learned)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
