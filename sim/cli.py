"""`mirosot sim ...` and `mirosot bench sim`: play, render, rank the tiers, benchmark."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

TEAM_NAMES = ("tier1", "tier2", "tier3", "tier4", "still")


def register(commands: Any, bench: Any) -> None:
    sim = commands.add_parser("sim", help="the simulator: play matches, render, rank opponents")
    verbs = sim.add_subparsers(dest="sim_command", required=True, metavar="VERB")

    match = verbs.add_parser("match", help="play a seeded match, write replay.html and match.json")
    match.add_argument("--home", default="tier4", choices=TEAM_NAMES)
    match.add_argument("--away", default="tier2", choices=TEAM_NAMES)
    match.add_argument("--seconds", type=float, default=None,
                       help="match seconds to play (default: the full match, two halves)")
    match.add_argument("--seed", type=int, default=0)
    match.add_argument("--out", type=Path, required=True, help="output directory")
    match.add_argument("--stride", type=int, default=None,
                       help="keep every n-th frame in the replay (default: about 30 fps)")
    match.set_defaults(func=_match)

    render = verbs.add_parser("render", help="write a PNG of the world at a time of a match")
    render.add_argument("--seed", type=int, default=0)
    render.add_argument("--out", type=Path, required=True, help="PNG file to write")
    render.add_argument("--time", type=float, default=0.0, dest="time_s",
                        help="match seconds to play before the picture (default 0: kick-off)")
    render.add_argument("--home", default="tier4", choices=TEAM_NAMES)
    render.add_argument("--away", default="tier2", choices=TEAM_NAMES)
    render.set_defaults(func=_render)

    tiers = verbs.add_parser("tiers", help="play each tier against the next one, print a table")
    tiers.add_argument("--matches", type=int, default=20)
    tiers.add_argument("--seconds", type=float, default=120.0)
    tiers.add_argument("--seed", type=int, default=0)
    tiers.add_argument("--json", action="store_true", help="print JSON instead of a table")
    tiers.set_defaults(func=_tiers)

    # `mirosot sim serve` (sim-in-the-loop) is added here by firmware_bridge/cli.py, which owns
    # it: sim never imports the on-site package (docs/architecture.md)
    sim.verbs = verbs  # type: ignore[attr-defined]

    sim_bench = bench.add_parser("sim", help="simulator speed: physics, matches, scaling with B")
    sim_bench.add_argument("--json", action="store_true", help="print only the JSON object")
    sim_bench.add_argument("--repeats", type=int, default=5)
    sim_bench.add_argument("--quick", action="store_true",
                           help="fewer frames and batch sizes (for a smoke test)")
    sim_bench.set_defaults(func=_bench)


def _positive(name: str, value: float | None) -> str | None:
    if value is not None and not value > 0:
        return f"--{name} must be positive, got {value}"
    return None


def _fail(message: str) -> int:
    print(f"mirosot sim: {message}", file=sys.stderr)
    return 2


def _match(args: argparse.Namespace) -> int:
    from sim.match import play_match
    from sim.replay_html import write_replay

    problem = _positive("seconds", args.seconds) or _positive("stride", args.stride)
    if problem or args.seed < 0:
        return _fail(problem or f"--seed must be >= 0, got {args.seed}")
    result = play_match(args.home, args.away, seconds=args.seconds, seed=args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "match.json").write_text(result.to_json() + "\n", encoding="utf-8")
    assert result.recording is not None
    stride = args.stride or max(1, round(result.fps / 30.0))
    title = f"{result.home} vs {result.away}, seed {args.seed}"
    write_replay(result.recording, args.out / "replay.html", title=title, stride=stride)
    home, away = (int(v) for v in result.score[0])
    print(f"{result.home} {home} : {away} {result.away}  "
          f"possession {result.possession[0, 0]:.2f}/{result.possession[0, 1]:.2f}  "
          f"-> {args.out / 'replay.html'}, {args.out / 'match.json'}")
    return 0


def _render(args: argparse.Namespace) -> int:
    from sim.match import play_match
    from sim.render import render_png

    if args.time_s < 0 or args.seed < 0:
        return _fail(f"--time and --seed must be >= 0, got {args.time_s}, {args.seed}")
    if args.time_s == 0:
        from sim.config import SimConfig
        from sim.world import World

        world = World(SimConfig(), 1, 0)
        world.reset()
        robots, ball, score, clock = world.robots[0], world.ball_pos[0], world.score[0], 0.0
        title = "kick-off"
    else:
        result = play_match(args.home, args.away, seconds=args.time_s, seed=args.seed)
        rec = result.recording
        assert rec is not None
        robots, ball, score, clock = rec.robots[-1], rec.ball[-1], rec.score[-1], rec.time_s[-1]
        title = f"{result.home} vs {result.away}, seed {args.seed}"
    label = f"{title}   {int(score[0])} : {int(score[1])}   t = {clock:.2f} s"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    render_png(args.out, robots, ball, title=label)
    print(f"wrote {args.out}")
    return 0


def _tiers(args: argparse.Namespace) -> int:
    from sim.tiers import format_table, rank_tiers

    problem = _positive("seconds", args.seconds) or _positive("matches", args.matches)
    if problem:
        return _fail(problem)
    report = rank_tiers(matches=args.matches, seconds=args.seconds, seed=args.seed)
    print(json.dumps(report, indent=1) if args.json else format_table(report))
    return 0 if report["ordering_holds"] else 1


def _bench(args: argparse.Namespace) -> int:
    from sim.bench import run_benchmarks

    if args.repeats < 1:
        return _fail(f"--repeats must be >= 1, got {args.repeats}")
    report = run_benchmarks(repeats=args.repeats, quick=args.quick,
                            progress=None if args.json else sys.stderr)
    print(json.dumps(report, indent=None if args.json else 1))
    return 0
