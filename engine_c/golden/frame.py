"""Golden model of csrc/frame.{h,c}: the input frame and its sanitising."""

from __future__ import annotations

from dataclasses import dataclass, field

from engine_c.golden.fixed import q16_wrap_angle

ROBOTS = 5
FIELD_PLAYERS = 4
GS_STOP, GS_PLAY = 0, 1
GS_KICKOFF_US, GS_KICKOFF_THEM = 2, 3
GS_PENALTY_US, GS_PENALTY_THEM = 4, 5
GS_FREE_KICK_US, GS_FREE_KICK_THEM = 6, 7
GS_FREE_BALL_US, GS_FREE_BALL_THEM = 8, 9
GS_GOAL_KICK_US, GS_GOAL_KICK_THEM = 10, 11
GS_COUNT = 12
COORD_LIMIT = 393216000  # 6000 mm in Q16
U32 = (1 << 32) - 1


@dataclass
class Robot:
    seen: int = 0
    x: int = 0
    y: int = 0
    theta: int = 0


@dataclass
class Frame:
    ball_seen: int = 0
    ball_x: int = 0
    ball_y: int = 0
    ours: list[Robot] = field(default_factory=lambda: [Robot() for _ in range(ROBOTS)])
    theirs: list[Robot] = field(default_factory=lambda: [Robot() for _ in range(ROBOTS)])
    game_state: int = 0
    frame: int = 0  # uint32_t


def clamp_coord(v: int) -> int:
    return COORD_LIMIT if v > COORD_LIMIT else -COORD_LIMIT if v < -COORD_LIMIT else v


def sanitize_robot(r: Robot) -> Robot:
    seen = 1 if r.seen != 0 else 0
    if not seen:
        return Robot()
    return Robot(1, clamp_coord(r.x), clamp_coord(r.y), q16_wrap_angle(r.theta))


def mirosot_frame_sanitize(f: Frame) -> Frame:
    seen = 1 if f.ball_seen != 0 else 0
    gs = f.game_state if 0 <= f.game_state < GS_COUNT else GS_STOP
    return Frame(
        ball_seen=seen,
        ball_x=clamp_coord(f.ball_x) if seen else 0,
        ball_y=clamp_coord(f.ball_y) if seen else 0,
        ours=[sanitize_robot(r) for r in f.ours],
        theirs=[sanitize_robot(r) for r in f.theirs],
        game_state=gs,
        frame=f.frame & U32,  # uint32_t
    )
