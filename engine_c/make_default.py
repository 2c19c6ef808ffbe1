"""Write engine_c/data/default.bin, the shipped default tables, from data/expert.rules.

Run from the repo root: ``.venv/bin/python -m engine_c.make_default``. The
expert consequents go in as one-hot q values (q_j[a] = 1 for the rule's
action, else 0) with selection_mode 1 (q-max): the engine then picks the
action with the largest summed firing strength, a fuzzy vote of the rules.
Eq 26's nearest action to the weighted mean of the action numbers would
turn a blend of "intercept" (4) and "mark" (6) into "clear" (5), which is no
rule's choice. No PNN samples (the PNN answers with uniform posteriors,
pnn.h; with no joint teammates it is not consulted).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine_c.rules import compile_rules, expert_text
from engine_c.tables import build_tables

DEFAULT_PATH = Path(__file__).resolve().parent / "data" / "default.bin"


def one_hot_votes(consequents: np.ndarray) -> np.ndarray:
    """(729, 6) q values that make q-max a fuzzy vote of the rules' consequents (1..6)."""
    consequents = np.asarray(consequents)
    votes = np.zeros((consequents.size, 6))
    votes[np.arange(consequents.size), consequents - 1] = 1.0
    return votes


def default_table_bytes() -> bytes:
    consequents = np.asarray(compile_rules(expert_text()))
    return build_tables(consequents, q_values=one_hot_votes(consequents),
                        params={"selection_mode": 1.0})


def main() -> int:
    data = default_table_bytes()
    DEFAULT_PATH.write_bytes(data)
    print(f"wrote {DEFAULT_PATH} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
