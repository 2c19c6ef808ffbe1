"""Vectorised motion helpers for scripted teams: poses in, wheel speeds out.

Every function takes poses of any batch shape `(..., 3)` (x, y, theta in the
team frame) and returns wheel speeds `(..., 2)` (left, right) in mm/s, so a
team drives all robots of all matches with one call. The controller is the
usual one for differential-drive soccer robots: turn toward the target
(driving backward when the target is behind, since a cube robot has no
front), and go forward in proportion to the cosine of the heading error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Defaults near a real MiroSot robot; a team built from a SimConfig uses its values.
DEFAULT_SPEED_MAX = 2000.0  # mm/s per wheel
DEFAULT_WHEEL_BASE = 68.0  # mm between the wheels of a 75 mm cube


@dataclass(frozen=True)
class DriveLimits:
    """What the pose controller may ask of a robot, and how hard it steers."""

    speed_max: float = DEFAULT_SPEED_MAX
    """Largest wheel speed sent, mm/s."""
    wheel_base: float = DEFAULT_WHEEL_BASE
    """Distance between the wheels, mm."""
    turn_gain: float = 10.0
    """Angular speed per radian of heading error, 1/s."""
    distance_gain: float = 6.0
    """Forward speed per mm of remaining distance (slows down near the target), 1/s."""

    def __post_init__(self) -> None:
        for name in ("speed_max", "wheel_base", "turn_gain", "distance_gain"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"DriveLimits.{name} must be a positive number, got {value}")

    @classmethod
    def from_config(cls, config: object) -> DriveLimits:
        """Limits matching a `sim.config.SimConfig` (its wheel speed limit and wheel base)."""
        speed = getattr(config, "wheel_speed_max_mm_s", DEFAULT_SPEED_MAX)
        base = getattr(config, "wheel_base_mm", DEFAULT_WHEEL_BASE)
        return cls(speed_max=float(speed), wheel_base=float(base))


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angle(s) wrapped into [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def unicycle_to_wheels(
    forward: np.ndarray, turn_rate: np.ndarray, limits: DriveLimits
) -> np.ndarray:
    """Wheel speeds for a forward speed (mm/s) and turn rate (rad/s), scaled into the limit.

    Scaling both wheels by the same factor keeps the path's curvature, so a
    saturated robot still turns the way it was told.
    """
    half_turn = turn_rate * (limits.wheel_base / 2.0)
    wheels = np.stack((forward - half_turn, forward + half_turn), axis=-1)
    peak = np.max(np.abs(wheels), axis=-1, keepdims=True)
    scale = np.minimum(1.0, limits.speed_max / np.maximum(peak, 1e-9))
    return wheels * scale


def go_to_point(
    pose: np.ndarray,
    target: np.ndarray,
    limits: DriveLimits,
    speed: np.ndarray | float | None = None,
    allow_reverse: bool = True,
    slow_down: bool | np.ndarray = True,
) -> np.ndarray:
    """Drive toward `target (..., 2)`; `speed` caps the forward speed (default the limit).

    With `slow_down` (a bool or a mask broadcasting to the batch shape) the
    robot brakes as it arrives; without, it passes through the target at full
    speed (pushing a ball).
    """
    cap = limits.speed_max if speed is None else speed
    delta = target - pose[..., :2]
    distance = np.hypot(delta[..., 0], delta[..., 1])
    error = wrap_angle(np.arctan2(delta[..., 1], delta[..., 0]) - pose[..., 2])
    direction = np.ones_like(error)
    if allow_reverse:
        behind = np.abs(error) > np.pi / 2.0
        error = np.where(behind, wrap_angle(error - np.pi), error)
        direction = np.where(behind, -1.0, 1.0)
    magnitude = np.where(slow_down, np.minimum(cap, limits.distance_gain * distance), cap)
    forward = direction * magnitude * np.maximum(np.cos(error), 0.0)
    return unicycle_to_wheels(forward, limits.turn_gain * error, limits)


def turn_to(
    pose: np.ndarray, heading: np.ndarray, limits: DriveLimits, symmetric: bool = False
) -> np.ndarray:
    """Spin in place toward `heading`; `symmetric` accepts facing either way along it."""
    error = wrap_angle(heading - pose[..., 2])
    if symmetric:
        error = wrap_angle(2.0 * error) / 2.0
    return unicycle_to_wheels(np.zeros_like(error), limits.turn_gain * error, limits)


def go_to_pose(
    pose: np.ndarray,
    target: np.ndarray,
    limits: DriveLimits,
    arrive_radius: float = 15.0,
    speed: np.ndarray | float | None = None,
) -> np.ndarray:
    """Drive to `target (..., 3)` (x, y, theta): reach the point, then turn to the heading."""
    delta = target[..., :2] - pose[..., :2]
    far = np.hypot(delta[..., 0], delta[..., 1])
    moving = go_to_point(pose, target[..., :2], limits, speed=speed)
    turning = turn_to(pose, target[..., 2], limits)
    return np.where((far > arrive_radius)[..., None], moving, turning)
