"""Dispatcher for the `mirosot` console script.

Each project package that has a ``cli`` module contributes its own verbs:
``register(commands, bench)`` adds sub-parsers to the top-level verbs and to
``mirosot bench``; ``mirosot bench all`` (mirosot/bench_all.py) then runs every
bench verb so registered. Every parser sets ``func`` (called with the parsed
arguments, returning an exit code). Handlers import their heavy modules
lazily so that ``mirosot --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys

from mirosot import bench_all

# Order fixes the order of verbs in --help. A package that is absent (for
# instance host_trainer on a match computer) simply contributes nothing.
PACKAGES = ("sim", "engine_c", "host_trainer", "firmware_bridge")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mirosot", description="MiroSot 5v5 MAS-RL decision system"
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    bench_parser = commands.add_parser("bench", help="run a benchmark and print JSON")
    bench = bench_parser.add_subparsers(dest="bench_target", required=True, metavar="TARGET")
    for name in PACKAGES:
        try:
            module = importlib.import_module(f"{name}.cli")
        except ModuleNotFoundError as err:
            if err.name in (name, f"{name}.cli"):
                continue
            raise
        module.register(commands, bench)
    bench_all.register(bench, dict(bench.choices))  # last: it runs the benches registered above
    return parser


def main(argv: list[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(words)
    args.command_line = shlex.join(["mirosot", *words])  # as typed, for the run's records
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
