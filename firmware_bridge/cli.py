"""`mirosot play`, `mirosot replay`, `mirosot bench bridge` (docs/onsite.md) and
`mirosot sim serve` (sim-in-the-loop, firmware_bridge/simlink.py)."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Any

EXIT_DIFFERENT = 1
EXIT_USAGE = 2


def register(commands: Any, bench: Any) -> None:
    play = commands.add_parser("play", help="run the match computer: vision -> engine -> radio")
    play.add_argument("--tables", default="default",
                      help="tables file, or 'default' for the packaged team (default)")
    play.add_argument("--vision", default="udp://127.0.0.1:10006",
                      help="UDP address to receive vision frames on")
    play.add_argument("--radio", required=True,
                      help="pyserial URL of the radio: /dev/ttyUSB0, socket://HOST:PORT, loop://")
    play.add_argument("--baud", type=int, default=115200, help="serial baud rate")
    play.add_argument("--write-timeout-ms", type=float, default=20.0,
                      help="how long the radio writer thread waits for the port to take a "
                           "packet; longer counts as a slow link (the frame loop never waits)")
    play.add_argument("--side", choices=("left", "right"), default="left",
                      help="the goal we defend in the camera's frame (left = -x)")
    play.add_argument("--log", required=True, type=Path, help="match log to create (.mlog)")
    play.add_argument("--referee", default="udp://127.0.0.1:10007",
                      help="UDP address for referee commands from scripts, or 'none'")
    play.add_argument("--vision-timeout-ms", type=float, default=100.0,
                      help="no fresh vision for this long stops every robot")
    play.add_argument("--game-state", default="stop",
                      help="game state at start (a docs/contracts.md name; default stop)")
    play.add_argument("--frames", type=int, default=None,
                      help="stop after answering this many vision frames (for tests)")
    play.add_argument("--display", choices=("auto", "live", "plain", "off"), default="auto",
                      help="operator display (auto: live on a terminal, else a status line)")
    play.set_defaults(func=_play)

    replay = commands.add_parser("replay", help="re-run a match log: verify bytes, or draw it")
    replay.add_argument("log", type=Path, help="match log (.mlog)")
    replay.add_argument("--verify", action="store_true",
                        help="exit 0 only if every output packet is reproduced byte for byte")
    replay.add_argument("--out", type=Path, default=None, help="write DIR/replay.html")
    replay.add_argument("--tables", default="default",
                        help="the tables file the log was played with (default: packaged)")
    replay.set_defaults(func=_replay)

    bridge = bench.add_parser("bridge", help="frame latency: vision UDP in -> radio bytes out")
    bridge.add_argument("--json", action="store_true", help="print only the JSON object")
    bridge.add_argument("--frames", type=int, default=2000)
    bridge.add_argument("--interval-ms", type=float, default=5.0,
                        help="time between vision packets")
    bridge.add_argument("--soak", type=float, default=None, metavar="SECONDS",
                        help="instead: play SECONDS of a real-time sim-in-the-loop match with "
                             "every fault injected on a schedule (firmware_bridge/soak.py)")
    bridge.add_argument("--seed", type=int, default=0, help="the soak's match seed")
    bridge.set_defaults(func=_bench)

    # Sim-in-the-loop lives with the on-site bridge it exercises (firmware_bridge.simlink):
    # vision out over UDP, radio bytes in over socket://, the world driven by what arrives.
    # It is a verb of `mirosot sim` (sim/cli.py leaves its verbs at `sim_parser.verbs`), and
    # absent where the simulator is not installed.
    sim_parser = commands.choices.get("sim")
    if sim_parser is not None:
        from firmware_bridge import simlink

        serve = sim_parser.verbs.add_parser("serve", help="play the world for a match computer: "
                                            "UDP vision out, radio bytes in over a TCP socket")
        simlink.add_arguments(serve)
        serve.set_defaults(func=simlink.run)


def _fail(message: str) -> int:
    print(f"mirosot: {message}", file=sys.stderr)
    return EXIT_USAGE


def _play(args: argparse.Namespace) -> int:
    from engine_c import GAME_STATES, Engine, TableError
    from firmware_bridge.console import Console
    from firmware_bridge.frameloop import FrameLoop, UdpVisionSource, engine_version
    from firmware_bridge.matchlog import MatchLogWriter
    from firmware_bridge.referee import RefereeCommand
    from firmware_bridge.replay import table_bytes
    from firmware_bridge.transport import SerialTransport
    from firmware_bridge.watchdog import StopSignals, send_exit_stops

    if not args.vision_timeout_ms > 0:
        return _fail(f"--vision-timeout-ms must be positive, got {args.vision_timeout_ms}")
    if not args.write_timeout_ms > 0:
        return _fail(f"--write-timeout-ms must be positive, got {args.write_timeout_ms}")
    if args.baud <= 0 or (args.frames is not None and args.frames < 0):
        return _fail("--baud must be positive and --frames non-negative")
    if args.game_state not in GAME_STATES:
        return _fail(f"--game-state must be one of {', '.join(GAME_STATES)}")
    with ExitStack() as stack:
        signals = stack.enter_context(StopSignals())
        try:
            tables = table_bytes(args.tables)
            engine = Engine(tables)
        except (OSError, TableError) as err:
            return _fail(f"cannot load tables {args.tables}: {err}")
        # Inputs first: a simulator starts sending the moment the radio connects.
        try:
            vision = UdpVisionSource(args.vision)
        except (ValueError, OSError) as err:
            return _fail(f"--vision {args.vision}: {err}")
        stack.callback(vision.close)
        try:
            console = Console(None if args.referee == "none" else args.referee,
                              display=args.display)
        except (ValueError, OSError) as err:
            return _fail(f"--referee {args.referee}: {err}")
        stack.callback(console.close)
        try:
            transport = stack.enter_context(
                SerialTransport(args.radio, baudrate=args.baud,
                                write_timeout=args.write_timeout_ms / 1000.0))
        except ValueError as err:
            return _fail(f"--radio {args.radio}: {err}")
        try:
            log = MatchLogWriter(args.log, hashlib.sha256(tables).digest(), engine_version(),
                                 background=True)  # the disk off the frame thread
        except OSError as err:
            return _fail(f"cannot create match log {args.log}: {err}")
        stack.callback(log.close)
        loop = FrameLoop(engine, transport, vision, referee=console, log=log, side=args.side,
                         game_state=RefereeCommand(GAME_STATES[args.game_state]),
                         vision_timeout_s=args.vision_timeout_ms / 1000.0)
        print(f"mirosot play: vision {vision.address}, radio {args.radio} "
              f"({transport.state.value}), referee {args.referee}, log {args.log}; "
              f"ctrl-c stops the robots and exits", file=sys.stderr, flush=True)
        try:
            loop.run(frames=args.frames, should_stop=lambda: signals.requested,
                     on_tick=lambda lp: console.show(lp.status))
        except KeyboardInterrupt:
            signals.signal_name = "SIGINT (twice)"
        finally:
            # Every way out (frames done, Ctrl-C, SIGTERM, an exception) stops the robots.
            went_out = send_exit_stops(loop)
            console.close()
            status = loop.status()
            print(f"mirosot play: {status.frames} frames, {status.packets} packets, "
                  f"stops {status.stops}, exit stop packets sent {went_out}; "
                  f"frame time p50 {status.frame_ms_p50:.3f} ms p99 {status.frame_ms_p99:.3f} ms"
                  + (f" (ended by {signals.signal_name})" if signals.signal_name else ""),
                  file=sys.stderr, flush=True)
    return 0


def _replay(args: argparse.Namespace) -> int:
    from firmware_bridge.matchlog import MatchLogError
    from firmware_bridge.replay import TablesMismatch, table_bytes, verify

    if not args.verify and args.out is None:
        return _fail("replay needs --verify and/or --out DIR")
    try:
        tables = table_bytes(args.tables)
    except OSError as err:
        return _fail(f"cannot read tables {args.tables}: {err}")
    code = 0
    try:
        if args.verify:
            report = verify(args.log, tables)
            print(report.summary())
            code = 0 if report.identical else EXIT_DIFFERENT
        if args.out is not None:
            from firmware_bridge.draw_log import write_html  # the one part that needs sim

            path = write_html(args.log, args.out, tables)
            print(f"wrote {path}")
    except (OSError, MatchLogError, TablesMismatch, ValueError) as err:
        return _fail(f"replay {args.log}: {err}")
    return code


def _bench(args: argparse.Namespace) -> int:
    from firmware_bridge.bench import run_bridge_bench

    if args.soak is not None:
        from firmware_bridge.soak import run_soak

        try:
            soak = run_soak(args.soak, seed=args.seed)
        except ValueError as err:
            return _fail(str(err))
        print(json.dumps(soak, indent=None if args.json else 1))
        return 0

    if args.frames < 10 or not args.interval_ms > 0:
        return _fail("--frames must be >= 10 and --interval-ms positive")
    report = run_bridge_bench(frames=args.frames, interval_s=args.interval_ms / 1000.0)
    print(json.dumps(report, indent=None if args.json else 1))
    return 0
