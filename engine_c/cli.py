"""engine_c's command-line verbs: ``mirosot bench engine [--json] [--quick]``."""

from __future__ import annotations

import argparse
import json
from typing import Any


def register(commands: Any, bench: Any) -> None:
    p = bench.add_parser("engine", help="time the C engine, its Python call and fuzzy baselines")
    p.add_argument("--json", action="store_true", help="print one JSON object only")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    p.set_defaults(func=_bench_engine)


def _bench_engine(args: argparse.Namespace) -> int:
    from engine_c.bench import run

    result = run(quick=args.quick)
    if args.json:
        print(json.dumps(result, sort_keys=True))
        return 0
    width = max(len(k) for k in result)
    for key in sorted(result):
        value = result[key]
        text = f"{value:.3f}" if isinstance(value, float) else str(value)
        print(f"{key:<{width}}  {text}")
    return 0
