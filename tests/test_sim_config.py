"""SimConfig / VisionConfig: defaults are valid, bad values are refused with clear messages."""

import math

import pytest

from engine_c import field
from sim.config import SimConfig, VisionConfig


def test_defaults_are_valid_and_follow_the_field() -> None:
    cfg = SimConfig()
    assert cfg.field_length_mm == field.FIELD_LENGTH
    assert cfg.field_width_mm == field.FIELD_WIDTH
    assert cfg.robots_per_team == 5
    assert cfg.half_seconds == 300.0
    assert math.isclose(cfg.sub_dt * cfg.substeps, cfg.dt)
    VisionConfig()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"fps": -60.0}, "SimConfig.fps must be > 0"),
        ({"fps": 0.0}, "SimConfig.fps must be > 0"),
        ({"fps": math.nan}, "SimConfig.fps must be finite"),
        ({"substeps": 0}, "SimConfig.substeps must be >= 1"),
        ({"substeps": 2.5}, "SimConfig.substeps must be an integer"),
        ({"wheel_speed_max_mm_s": math.inf}, "SimConfig.wheel_speed_max_mm_s must be finite"),
        ({"wheel_base_mm": 200.0}, "SimConfig.wheel_base_mm must be <= 75"),
        ({"wall_restitution": 1.5}, "SimConfig.wall_restitution must be <= 1"),
        ({"robot_restitution": -0.1}, "SimConfig.robot_restitution must be >= 0"),
        ({"robots_per_team": 6}, "SimConfig.robots_per_team must be <= 5"),
        ({"robots_per_team": 3}, "SimConfig.robots_per_team must be 5"),
        ({"field_length_mm": 50.0}, "SimConfig.field_length_mm must be >= 1750"),
        ({"field_width_mm": 70.0}, "SimConfig.field_width_mm must be >= 1350"),
        ({"half_seconds": 0.0}, "SimConfig.half_seconds must be > 0"),
        ({"placement_seconds": -1.0}, "SimConfig.placement_seconds must be >= 0"),
        ({"max_defenders_goal_area": 0}, "SimConfig.max_defenders_goal_area must be >= 1"),
        ({"fps": "fast"}, "SimConfig.fps must be a number"),
    ],
)
def test_bad_sim_config_names_field_and_limit(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace(".", r"\.", 1)):
        SimConfig(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"pos_sigma_mm": -1.0}, "VisionConfig.pos_sigma_mm must be >= 0"),
        ({"angle_sigma_rad": math.nan}, "VisionConfig.angle_sigma_rad must be finite"),
        ({"latency_frames": -1}, "VisionConfig.latency_frames must be >= 0"),
        ({"latency_frames": 1.5}, "VisionConfig.latency_frames must be an integer"),
        ({"ball_dropout": 1.2}, "VisionConfig.ball_dropout must be <= 1"),
        ({"robot_dropout": -0.01}, "VisionConfig.robot_dropout must be >= 0"),
    ],
)
def test_bad_vision_config_names_field_and_limit(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace(".", r"\.", 1)):
        VisionConfig(**kwargs)


def test_configs_are_frozen() -> None:
    cfg = SimConfig()
    with pytest.raises(AttributeError):
        cfg.fps = 30.0  # type: ignore[misc]
