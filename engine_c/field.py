"""FIRA MiroSot middle-league (5 vs 5) field and object dimensions: the one place they live.

Frame (the design's convention): origin at the field centre, +x toward the
opponent's goal, +y to the left of +x, angles counter-clockwise from +x.
Lengths in millimetres, masses in grams.

It lives in engine_c, the one package every other one already needs, so that the
simulator (sim), the trainer and the match computer (firmware_bridge: the range checks
on vision packets) share one home without the match computer importing the simulator.
Pure Python, no import of the project; the C engine's own geometry (csrc/geom.h,
golden/geom.py) is checked against it (tests/test_engine_features.py).
"""

from __future__ import annotations

from dataclasses import dataclass

# --- Field ---------------------------------------------------------------
FIELD_LENGTH = 2200.0  # x extent, wall to wall (goal lines on the walls)
FIELD_WIDTH = 1800.0  # y extent, wall to wall
HALF_LENGTH = FIELD_LENGTH / 2.0
HALF_WIDTH = FIELD_WIDTH / 2.0
CORNER_TRIANGLE = 70.0  # legs of the isosceles corner triangles

# --- Goals ---------------------------------------------------------------
GOAL_WIDTH = 400.0  # mouth, along y
GOAL_DEPTH = 150.0  # behind the goal line, along x
GOAL_HALF_WIDTH = GOAL_WIDTH / 2.0

# --- Areas (depth along x from the goal line, width along y) -------------
GOAL_AREA_DEPTH = 150.0
GOAL_AREA_WIDTH = 500.0
PENALTY_AREA_DEPTH = 350.0
PENALTY_AREA_WIDTH = 800.0
CENTRE_CIRCLE_RADIUS = 250.0

# --- Marks ---------------------------------------------------------------
FREE_BALL_MARK_X = 550.0  # free-ball marks at (±550, ±600)
FREE_BALL_MARK_Y = 600.0
PENALTY_MARK_DISTANCE = 375.0  # from the goal line toward the centre
FREE_BALL_ROBOT_DISTANCE = 250.0  # robots stand 25 cm from the ball at a free ball

# --- Bodies --------------------------------------------------------------
ROBOT_SIZE = 75.0  # robots are 75 mm cubes
ROBOT_HALF = ROBOT_SIZE / 2.0
BALL_DIAMETER = 42.7  # an orange golf ball
BALL_RADIUS = BALL_DIAMETER / 2.0
BALL_MASS_G = 46.0
ROBOTS_PER_TEAM = 5

# --- Match ---------------------------------------------------------------
HALF_SECONDS = 300.0  # two halves of 5 minutes
STALEMATE_SECONDS = 10.0  # free ball after 10 s without progress
KEEPER_HOLD_SECONDS = 10.0  # keeper may not hold the ball longer


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle, used for the goal and penalty areas."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def contains(self, x: float, y: float) -> bool:
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


def goal_area(side: int) -> Rect:
    """Goal area in front of the goal at ``side * HALF_LENGTH`` (side = -1 home, +1 opponent)."""
    return _area(side, GOAL_AREA_DEPTH, GOAL_AREA_WIDTH)


def penalty_area(side: int) -> Rect:
    """Penalty area in front of the goal at ``side * HALF_LENGTH``."""
    return _area(side, PENALTY_AREA_DEPTH, PENALTY_AREA_WIDTH)


def _area(side: int, depth: float, width: float) -> Rect:
    if side not in (-1, 1):
        raise ValueError(f"side must be -1 or +1, got {side}")
    line = side * HALF_LENGTH
    inner = line - side * depth
    return Rect(min(line, inner), max(line, inner), -width / 2.0, width / 2.0)


def penalty_mark(side: int) -> tuple[float, float]:
    """Penalty mark in front of the goal at ``side * HALF_LENGTH``."""
    return (side * (HALF_LENGTH - PENALTY_MARK_DISTANCE), 0.0)


FREE_BALL_MARKS = tuple(
    (sx * FREE_BALL_MARK_X, sy * FREE_BALL_MARK_Y) for sx in (-1, 1) for sy in (-1, 1)
)
