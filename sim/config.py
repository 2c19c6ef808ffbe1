"""Simulator and vision-model parameters, validated at construction.

Every field has a default near a real MiroSot middle-league robot (see
docs/sim.md for the reasons); a bad value is refused with a `ValueError`
that names the field and the limit it broke.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from engine_c import field


def _require(name: str, value: float, *, low: float | None = None, high: float | None = None,
             low_open: bool = False) -> None:
    """Raise ValueError unless `value` is finite and inside [low, high] (low open if asked)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    if low is not None:
        if low_open and value <= low:
            raise ValueError(f"{name} must be > {low}, got {value}")
        if not low_open and value < low:
            raise ValueError(f"{name} must be >= {low}, got {value}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {value}")


def _require_int(name: str, value: int, *, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    _require(name, value, low=low, high=high)


@dataclass(frozen=True)
class SimConfig:
    """Physics, match and referee parameters of the batched simulator."""

    fps: float = 60.0
    """Frames per second: one `World.step` is one vision/command frame (cameras run 30-60 Hz)."""
    substeps: int = 3
    """Integration sub-steps per frame for drive dynamics and the ball (>= 1)."""
    wheel_base_mm: float = 68.0
    """Distance between the two wheels, mm (a 75 mm cube leaves ~68 mm)."""
    wheel_speed_max_mm_s: float = 2000.0
    """Largest wheel speed, mm/s (typical MiroSot motors give 1.5-2.5 m/s)."""
    wheel_accel_max_mm_s2: float = 8000.0
    """Largest change of a wheel's speed per second, mm/s^2 (tyre grip limits it to ~6-10 m/s^2)."""
    ball_rolling_decel_mm_s2: float = 400.0
    """Rolling-friction deceleration of the golf ball on the board, mm/s^2."""
    ball_speed_max_mm_s: float = 5000.0
    """Ball speed cap, mm/s; a pushed golf ball never gets faster, and it bounds tunnelling."""
    wall_restitution: float = 0.6
    """Fraction of the normal speed the ball keeps when it bounces off a wall (0..1)."""
    robot_restitution: float = 0.4
    """Fraction of the normal relative speed the ball keeps when it bounces off a robot (0..1)."""
    half_seconds: float = field.HALF_SECONDS
    """Length of one half, s (two halves; ends swap at half time)."""
    stalemate_seconds: float = field.STALEMATE_SECONDS
    """A ball that makes no progress for this long gives a free ball, s."""
    stalemate_radius_mm: float = 50.0
    """The ball 'makes progress' when it leaves the circle of this radius around where it rested."""
    keeper_hold_seconds: float = field.KEEPER_HOLD_SECONDS
    """A keeper touching the ball in its own goal area this long is holding it, s."""
    placement_seconds: float = 3.0
    """Positioning phase of a referee situation: the ball is held at its mark this long, s."""
    area_foul_grace_seconds: float = 1.0
    """After play resumes, area fouls are not called for this long, s: the robots are
    leaving the placements of the restart (without it, defenders running back to their
    area at a penalty kick would be called for a new penalty before the first is taken)."""
    max_defenders_goal_area: int = 1
    """More defending robots than this touching their own goal area gives a penalty kick."""
    max_defenders_penalty_area: int = 3
    """More defending robots than this touching their own penalty area gives a penalty kick."""
    max_attackers_goal_area: int = 1
    """More attacking robots than this touching the opponent's goal area gives a goal kick."""
    robots_per_team: int = field.ROBOTS_PER_TEAM
    """Robots per team; the 5 vs 5 rules allow at most 5."""
    field_length_mm: float = field.FIELD_LENGTH
    """Field length wall to wall along x, mm."""
    field_width_mm: float = field.FIELD_WIDTH
    """Field width wall to wall along y, mm."""

    def __post_init__(self) -> None:
        try:
            self._validate()
        except ValueError as err:
            raise ValueError(f"SimConfig.{err}") from None

    def _validate(self) -> None:
        _require("fps", self.fps, low=0.0, low_open=True, high=10_000.0)
        _require_int("substeps", self.substeps, low=1, high=1000)
        _require("wheel_base_mm", self.wheel_base_mm, low=1.0, high=field.ROBOT_SIZE)
        _require("wheel_speed_max_mm_s", self.wheel_speed_max_mm_s, low=0.0, low_open=True,
                 high=10_000.0)
        _require("wheel_accel_max_mm_s2", self.wheel_accel_max_mm_s2, low=0.0, low_open=True)
        _require("ball_rolling_decel_mm_s2", self.ball_rolling_decel_mm_s2, low=0.0)
        _require("ball_speed_max_mm_s", self.ball_speed_max_mm_s, low=0.0, low_open=True,
                 high=20_000.0)
        _require("wall_restitution", self.wall_restitution, low=0.0, high=1.0)
        _require("robot_restitution", self.robot_restitution, low=0.0, high=1.0)
        _require("half_seconds", self.half_seconds, low=0.0, low_open=True)
        _require("stalemate_seconds", self.stalemate_seconds, low=0.0, low_open=True)
        _require("stalemate_radius_mm", self.stalemate_radius_mm, low=0.0, low_open=True)
        _require("keeper_hold_seconds", self.keeper_hold_seconds, low=0.0, low_open=True)
        _require("placement_seconds", self.placement_seconds, low=0.0)
        _require("area_foul_grace_seconds", self.area_foul_grace_seconds, low=0.0)
        _require_int("max_defenders_goal_area", self.max_defenders_goal_area, low=1, high=5)
        _require_int("max_defenders_penalty_area", self.max_defenders_penalty_area, low=1,
                     high=5)
        _require_int("max_attackers_goal_area", self.max_attackers_goal_area, low=0, high=5)
        _require_int("robots_per_team", self.robots_per_team, low=1, high=field.ROBOTS_PER_TEAM)
        if self.robots_per_team != field.ROBOTS_PER_TEAM:
            # The state arrays, vision frames and the engine are all shaped for 5 robots.
            raise ValueError(
                f"robots_per_team must be {field.ROBOTS_PER_TEAM} (5 vs 5 rules and array "
                f"shapes), got {self.robots_per_team}"
            )
        # Goals, areas and marks keep their engine_c.field sizes; another field size is
        # accepted only if all of them still fit (which also means it holds a robot).
        min_length = 2.0 * (
            field.FREE_BALL_MARK_X + field.FREE_BALL_ROBOT_DISTANCE + field.ROBOT_SIZE
        )
        min_width = 2.0 * (field.FREE_BALL_MARK_Y + field.ROBOT_SIZE)
        _require("field_length_mm", self.field_length_mm, low=min_length, high=20_000.0)
        _require("field_width_mm", self.field_width_mm, low=min_width, high=20_000.0)

    @property
    def dt(self) -> float:
        """Frame time, s."""
        return 1.0 / self.fps

    @property
    def sub_dt(self) -> float:
        """Sub-step time, s."""
        return 1.0 / (self.fps * self.substeps)


@dataclass(frozen=True)
class VisionConfig:
    """What the overhead vision system adds to the truth: noise, latency, drop-outs."""

    pos_sigma_mm: float = 1.4
    """Standard deviation of the Gaussian noise on every x and y, mm."""
    angle_sigma_rad: float = 0.01
    """Standard deviation of the Gaussian noise on a robot's heading, rad."""
    latency_frames: int = 1
    """Frames between the world state and the vision frame that reports it (0 = none)."""
    ball_dropout: float = 0.05
    """Probability that the ball is not detected in a frame."""
    robot_dropout: float = 0.005
    """Probability that a robot is not detected in a frame."""

    def __post_init__(self) -> None:
        try:
            self._validate()
        except ValueError as err:
            raise ValueError(f"VisionConfig.{err}") from None

    def _validate(self) -> None:
        _require("pos_sigma_mm", self.pos_sigma_mm, low=0.0, high=1000.0)
        _require("angle_sigma_rad", self.angle_sigma_rad, low=0.0, high=math.pi)
        _require_int("latency_frames", self.latency_frames, low=0, high=600)
        _require("ball_dropout", self.ball_dropout, low=0.0, high=1.0)
        _require("robot_dropout", self.robot_dropout, low=0.0, high=1.0)


def field_names(config_type: type) -> list[str]:
    """Names of a config dataclass's fields (used by the CLI and the docs)."""
    return [f.name for f in fields(config_type)]
