"""Sim-in-the-loop: the simulator plays the field, the camera and the robots' radios.

``mirosot sim serve`` (``add_arguments`` / ``run``; the verb lives in sim/cli.py)
runs one match of the batched simulator with our team as team 0 and a
scripted tier as team 1. Each frame it

1. sends the game state of team 0 to the match computer's referee channel when
   it changes (the simulator plays the operator too), and ``swap_sides`` when
   the half changes;
2. publishes team 0's vision frame over UDP (``VisionSender``) in the camera's
   frame: the field's absolute frame (rotated by pi with ``flip_camera``, for a
   match computer started with ``--side right``);
3. takes the radio bytes that arrive on its TCP port, which the match computer
   opens as ``socket://127.0.0.1:PORT``, decodes them with both the Python and
   the C firmware decoder (counting any disagreement) and drives our robots
   with them: STOP_ALL means zero wheels;
4. steps the world.

**Lock-step** waits after each vision frame for the packet that answers it
(the first engine packet, flags 0; stop packets are not answers), so the
match does not depend on timing: the same seed gives the same match.
**Real time** sends frames at the simulator's rate and uses the newest packet,
with the firmware's watchdog: no valid packet for ``firmware_timeout_s`` stops the robots.

Fault injection for the end-to-end tests: ``vision_gap`` (the camera goes
silent for some wall-clock seconds at a match time) and ``radio_gap`` (the
radio port vanishes: the connection and the listener are closed, and come
back after some wall-clock seconds, on the same port).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import select
import socket
import sys
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from firmware_bridge import radio
from firmware_bridge.referee import RefereeCommand, send_command
from firmware_bridge.vision_udp import (
    DEFAULT_ADDRESS,
    VisionSender,
    mirrored,
    pack_vision,
    unpack_vision,
)

DEFAULT_RADIO_PORT = 10008


@dataclass
class SimLinkOptions:
    seconds: float = 30.0
    seed: int = 0
    opponent: str = "tier3"
    lockstep: bool = True
    vision_address: str = DEFAULT_ADDRESS
    referee_address: str | None = "udp://127.0.0.1:10007"
    radio_port: int = DEFAULT_RADIO_PORT  # 0: any free port (see SimLink.port)
    perfect_vision: bool = False
    flip_camera: bool = False
    answer_timeout_s: float = 1.0
    connect_timeout_s: float = 10.0
    firmware_timeout_s: float = 0.1
    vision_gap: tuple[float, float] | None = None  # (match second, wall seconds)
    radio_gap: tuple[float, float] | None = None  # (match second, wall seconds)


@dataclass
class SimLinkResult:
    frames: int = 0
    score: list[int] = field(default_factory=lambda: [0, 0])
    packets: int = 0
    stop_packets: int = 0
    frames_bad: int = 0
    decoder_disagreements: int = 0
    connections: int = 0
    lockstep_timeouts: int = 0
    moving_frames: int = 0  # frames in which some robot of ours got a non-zero command
    trajectory_sha256: str = ""
    connected: bool = False
    # vision gap: seconds from the last frame sent to the first STOP_ALL received
    vision_gap_stop_after_s: float | None = None
    vision_gap_engine_packets: int = 0  # engine packets that arrived during the gap
    # radio gap
    radio_gap_reconnected: bool = False
    radio_gap_first_flags: int | None = None  # flags of the first packet after reconnecting
    radio_gap_engine_packets_after: int = 0


class RadioServer:
    """The robots' side of the virtual radio: a TCP listener on 127.0.0.1, one client."""

    def __init__(self, port: int = 0) -> None:
        self.port = port
        self._listener: socket.socket | None = None
        self._conn: socket.socket | None = None
        self.py = radio.Decoder()
        self.c: Any = None
        try:
            from firmware_bridge.firmware.decoder import CDecoder

            self.c = CDecoder()
        except ImportError:  # the C decoder is not built: the Python one alone
            self.c = None
        self.connections = 0
        self.disagreements = 0
        self.listen()

    def listen(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", self.port))
        sock.listen(1)
        sock.setblocking(False)
        self.port = sock.getsockname()[1]
        self._listener = sock

    def drop(self) -> None:
        """The port vanishes: close the connection and stop listening."""
        for s in (self._conn, self._listener):
            if s is not None:
                s.close()
        self._conn = self._listener = None
        self.py = radio.Decoder()  # a new port starts with an empty receive buffer
        if self.c is not None:
            self.c = type(self.c)()

    @property
    def connected(self) -> bool:
        return self._conn is not None

    def _accept(self) -> None:
        if self._listener is None:
            return
        try:
            conn, _ = self._listener.accept()
        except (BlockingIOError, InterruptedError):
            return
        if self._conn is not None:
            self._conn.close()  # the match computer reconnected: the old link is dead
        conn.setblocking(False)
        self._conn = conn
        self.connections += 1

    def receive(self, timeout: float) -> list[tuple[float, radio.RadioPacket]]:
        """Packets (with arrival time) that arrive within ``timeout`` s (0: only waiting ones)."""
        waitables = [s for s in (self._listener, self._conn) if s is not None]
        if waitables:
            ready = select.select(waitables, [], [], max(0.0, timeout))[0]
        else:
            time.sleep(max(0.0, timeout))
            ready = []
        if self._listener is not None and self._listener in ready:
            self._accept()
        if self._conn is None or self._conn not in ready:
            return []
        try:
            data = self._conn.recv(1 << 16)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            data = b""
        if not data:  # the match computer closed its end
            self._conn.close()
            self._conn = None
            return []
        now = time.monotonic()
        packets = self.py.feed(data)
        if self.c is not None and self.c.feed(data) != packets:
            self.disagreements += 1
        return [(now, p) for p in packets]

    @property
    def frames_bad(self) -> int:
        return self.py.frames_bad

    def close(self) -> None:
        self.drop()


def camera_datagram(frame_no: int, time_s: float, ball: np.ndarray, ours: np.ndarray,
                    theirs: np.ndarray, rotate: bool) -> bytes:
    """Team 0's view as the camera sends it: rotated by pi when asked."""
    datagram = pack_vision(frame_no, time_s, ball, ours, theirs)
    if rotate:
        p = mirrored(unpack_vision(datagram))
        datagram = pack_vision(p.frame, p.capture_time, p.ball, p.ours, p.theirs)
    return datagram


class SimLink:
    """One sim-in-the-loop match; see the module docstring."""

    def __init__(self, options: SimLinkOptions) -> None:
        from sim.config import SimConfig, VisionConfig
        from sim.drive import DriveLimits
        from sim.match import derive_seeds
        from sim.opponents import make_team
        from sim.vision import VisionModel
        from sim.world import World

        if not (math.isfinite(options.seconds) and options.seconds > 0):
            raise ValueError(f"seconds must be positive, got {options.seconds}")
        self.options = options
        self.config = SimConfig()
        world_seed, vision_seed, _, away_seed = derive_seeds(options.seed)
        self.world = World(self.config, 1, world_seed)
        self.eyes = VisionModel(VisionConfig(), 1, vision_seed)
        self.opponent = make_team(options.opponent, limits=DriveLimits.from_config(self.config),
                                  fps=self.config.fps)
        self.opponent.reset(1, away_seed)
        self.server = RadioServer(options.radio_port)
        self.vision = VisionSender(options.vision_address)
        self.result = SimLinkResult()
        self._digest = hashlib.sha256()
        self._ours = np.zeros((5, 2))
        self._last_valid_at = -math.inf
        self._game_state: int | None = None
        self._half = 0

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def radio_url(self) -> str:
        return f"socket://127.0.0.1:{self.port}"

    # --- pieces --------------------------------------------------------------------

    def _note(self, packets: list[tuple[float, radio.RadioPacket]]) -> None:
        for arrived, packet in packets:
            self.result.packets += 1
            self.result.stop_packets += packet.stop_all
            self._last_valid_at = arrived

    def _apply(self, packet: radio.RadioPacket) -> None:
        self._ours = np.zeros((5, 2)) if packet.stop_all else packet.wheels.astype(float)

    def _referee(self) -> None:
        if self.options.referee_address is None:
            return
        half = int(self.world.half[0])
        if half != self._half:
            self._half = half
            send_command(RefereeCommand.SWAP_SIDES, self.options.referee_address)
        code = int(self.world.game_state_codes(0)[0])
        if code != self._game_state:
            self._game_state = code
            send_command(RefereeCommand(code), self.options.referee_address)

    def _publish(self) -> tuple[Any, Any]:
        w = self.world
        if self.options.perfect_vision:
            frame0, frame1 = w.true_frame(0), w.true_frame(1)
        else:
            frame0, frame1 = self.eyes.observe(w)
        rotate = (int(w.team_sign(0)[0]) < 0) != self.options.flip_camera
        self.vision.send(camera_datagram(int(w.frame[0]), float(w.time_s[0]), frame0.ball[0],
                                         frame0.ours[0], frame0.theirs[0], rotate))
        return frame0, frame1

    def _await_answer(self) -> None:
        """Lock-step: the engine packet that answers the frame just sent.

        A STOP_ALL packet is never taken as the answer while an engine packet may
        still come: a watchdog stop sent just before the frame arrived can overtake
        the answer, and taking it would make the match depend on timing. Only when
        no engine packet comes within ``answer_timeout_s`` (a link fault) does the
        last stop, or the firmware watchdog's zero, apply.
        """
        deadline = time.monotonic() + self.options.answer_timeout_s
        while (left := deadline - time.monotonic()) > 0:
            packets = self.server.receive(left)
            self._note(packets)
            for _, packet in packets:
                if not packet.stop_all:
                    self._apply(packet)
                    return
        self.result.lockstep_timeouts += 1
        self._ours = np.zeros((5, 2))  # a stop, or no answer: the robots stand

    def _realtime_frame(self, frame_end: float) -> None:
        while (left := frame_end - time.monotonic()) > 0:
            packets = self.server.receive(left)
            self._note(packets)
            for _, packet in packets:
                self._apply(packet)
        if time.monotonic() - self._last_valid_at > self.options.firmware_timeout_s:
            self._ours = np.zeros((5, 2))

    def _step(self, frame1: Any) -> None:
        theirs = self.opponent.act(frame1)
        commands = np.stack((self._ours[None], np.asarray(theirs)), axis=1)
        self.world.step(commands)
        self.result.frames += 1
        self.result.moving_frames += bool(np.any(self._ours != 0))
        self._digest.update(self.world.robots.tobytes() + self.world.ball_pos.tobytes())

    # --- faults ----------------------------------------------------------------------

    def _vision_gap(self, wall_s: float) -> None:
        last_sent = time.monotonic()
        end = last_sent + wall_s
        while (left := end - time.monotonic()) > 0:
            packets = self.server.receive(left)
            self._note(packets)
            for arrived, packet in packets:
                if packet.stop_all and self.result.vision_gap_stop_after_s is None:
                    self.result.vision_gap_stop_after_s = arrived - last_sent
                elif not packet.stop_all and arrived - last_sent > 0.02:
                    # an engine answer to the last frame may still be on its way
                    self.result.vision_gap_engine_packets += 1
                self._apply(packet)

    def _radio_gap(self, wall_s: float) -> None:
        self.server.drop()
        end = time.monotonic() + wall_s
        dt = self.config.dt
        while time.monotonic() < end:  # the world goes on; our robots have no radio
            self._ours = np.zeros((5, 2))
            self._referee()
            _, frame1 = self._publish()
            time.sleep(dt)
            self._step(frame1)
        self.server.listen()
        deadline = time.monotonic() + self.options.connect_timeout_s
        first: radio.RadioPacket | None = None
        while first is None and time.monotonic() < deadline:
            self._referee()
            _, frame1 = self._publish()
            packets = self.server.receive(dt)
            self._note(packets)
            if packets:
                first = packets[0][1]
                for _, packet in packets:
                    self._apply(packet)
            self._step(frame1)
        self.result.radio_gap_reconnected = first is not None
        self.result.radio_gap_first_flags = None if first is None else first.flags
        self._engine_after_gap = first is not None

    # --- the match ---------------------------------------------------------------------

    def wait_for_client(self) -> bool:
        deadline = time.monotonic() + self.options.connect_timeout_s
        while not self.server.connected and time.monotonic() < deadline:
            self._note(self.server.receive(0.02))
        return self.server.connected

    def run(self, should_stop: Any = None) -> SimLinkResult:
        opts = self.options
        self.result.connected = self.wait_for_client()
        frames = int(round(opts.seconds * self.config.fps))
        vision_gap, radio_gap = opts.vision_gap, opts.radio_gap
        self._engine_after_gap = False
        next_frame = time.monotonic()
        try:
            for _ in range(frames):
                if should_stop is not None and should_stop():
                    break
                t = float(self.world.time_s[0])
                if vision_gap is not None and t >= vision_gap[0]:
                    self._vision_gap(vision_gap[1])
                    vision_gap = None
                    next_frame = time.monotonic()
                if radio_gap is not None and t >= radio_gap[0]:
                    self._radio_gap(radio_gap[1])
                    radio_gap = None
                    next_frame = time.monotonic()
                if opts.lockstep:
                    # Whatever came before this frame cannot answer it.
                    self._note(self.server.receive(0))
                self._referee()
                _, frame1 = self._publish()
                if opts.lockstep:
                    self._await_answer()
                else:
                    next_frame += self.config.dt
                    self._realtime_frame(next_frame)
                if self._engine_after_gap and not np.all(self._ours == 0):
                    self.result.radio_gap_engine_packets_after += 1
                self._step(frame1)
                if bool(self.world.finished[0]):
                    break
        finally:
            self.result.score = [int(v) for v in self.world.score[0]]
            self.result.frames_bad = self.server.frames_bad
            self.result.decoder_disagreements = self.server.disagreements
            self.result.connections = self.server.connections
            self.result.trajectory_sha256 = self._digest.hexdigest()
        return self.result

    def close(self) -> None:
        self.server.close()
        self.vision.close()


# --- the `mirosot sim serve` verb ------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=30.0, help="match seconds to play")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--opponent", default="tier3",
                        choices=("tier1", "tier2", "tier3", "tier4", "still"))
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                        help="lockstep: wait for each frame's radio packet (deterministic)")
    parser.add_argument("--vision", default=DEFAULT_ADDRESS,
                        help="UDP address of the match computer's vision input")
    parser.add_argument("--referee", default="udp://127.0.0.1:10007",
                        help="UDP address of its referee channel, or 'none' (an operator)")
    parser.add_argument("--radio-port", type=int, default=DEFAULT_RADIO_PORT,
                        help="TCP port on 127.0.0.1 for the radio (0: any free port)")
    parser.add_argument("--perfect-vision", action="store_true",
                        help="no vision noise, latency or drop-outs")
    parser.add_argument("--flip-camera", action="store_true",
                        help="camera frame rotated by pi (play the match computer --side right)")
    parser.add_argument("--connect-timeout", type=float, default=30.0,
                        help="seconds to wait for the match computer to connect")


def run(args: argparse.Namespace) -> int:
    if not (0 <= args.radio_port <= 65535) or args.seed < 0:
        print("mirosot sim serve: --radio-port must be 0..65535 and --seed >= 0",
              file=sys.stderr)
        return 2
    options = SimLinkOptions(
        seconds=args.seconds, seed=args.seed, opponent=args.opponent,
        lockstep=args.mode == "lockstep", vision_address=args.vision,
        referee_address=None if args.referee == "none" else args.referee,
        radio_port=args.radio_port, perfect_vision=args.perfect_vision,
        flip_camera=args.flip_camera, connect_timeout_s=args.connect_timeout)
    try:
        link = SimLink(options)
    except (ValueError, OSError) as err:
        print(f"mirosot sim serve: {err}", file=sys.stderr)
        return 2
    print(f"sim serve: radio {link.radio_url}  vision -> {args.vision}  "
          f"referee -> {args.referee}", flush=True)
    try:
        result = link.run()
    except KeyboardInterrupt:
        result = link.result
    finally:
        link.close()
    print(json.dumps(asdict(result)), flush=True)
    return 0 if result.connected else 1
