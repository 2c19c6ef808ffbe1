"""Write engine_c/data/default.bin, the shipped default tables, from data/expert.rules.

Run from the repo root: ``.venv/bin/python -m engine_c.make_default``. The
default carries only the compact greedy consequents (no q values) and no PNN
samples (the PNN then answers with uniform posteriors, pnn.h).
"""

from __future__ import annotations

from pathlib import Path

from engine_c.rules import compile_rules, expert_text
from engine_c.tables import build_tables

DEFAULT_PATH = Path(__file__).resolve().parent / "data" / "default.bin"


def default_table_bytes() -> bytes:
    return build_tables(compile_rules(expert_text()))


def main() -> int:
    data = default_table_bytes()
    DEFAULT_PATH.write_bytes(data)
    print(f"wrote {DEFAULT_PATH} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
