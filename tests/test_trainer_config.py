"""TrainConfig: defaults, TOML loading, validation messages."""

from __future__ import annotations

from pathlib import Path

import pytest

from host_trainer.method.config import TrainConfig

QUICK = Path(__file__).resolve().parents[1] / "host_trainer" / "configs" / "quick.toml"


def test_defaults_valid_and_schedules() -> None:
    c = TrainConfig(trials=11, lr_start=0.1, lr_end=0.001, temperature_start=1.0,
                    temperature_end=0.01)
    assert c.n_joint == 6**4
    assert c.learning_rate(0) == pytest.approx(0.1) and c.learning_rate(10) == pytest.approx(0.001)
    assert c.learning_rate(5) == pytest.approx(0.01)  # geometric midpoint
    assert c.temperature(5) == pytest.approx(0.1)


def test_quick_toml_loads() -> None:
    c = TrainConfig.from_toml(QUICK)
    assert c.trials >= 1 and c.curriculum[0] == "tier1"


def test_toml_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("gama = 0.9\n")
    with pytest.raises(ValueError, match="unknown TrainConfig field"):
        TrainConfig.from_toml(bad)
    bad.write_text("gamma = [\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        TrainConfig.from_toml(bad)
    with pytest.raises(ValueError, match="does not exist"):
        TrainConfig.from_toml(tmp_path / "missing.toml")
    ok = tmp_path / "ok.toml"
    ok.write_text("[train]\nseed = 3\ntrace_kind = 'accumulating'\n")
    assert TrainConfig.from_toml(ok).seed == 3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gamma": 1.5}, "TrainConfig.gamma"),
        ({"matches": 0}, "TrainConfig.matches"),
        ({"n_joint_teammates": 4}, "TrainConfig.n_joint_teammates"),
        ({"trace_kind": "dutch"}, "TrainConfig.trace_kind"),
        ({"selection": "argmax"}, "TrainConfig.selection"),
        ({"curriculum": ["tier9"]}, "TrainConfig.curriculum"),
        ({"curriculum": []}, "TrainConfig.curriculum"),
        ({"pnn_sigma": 0.0}, "TrainConfig.pnn_sigma"),
        ({"lr_start": float("nan")}, "TrainConfig.lr_start"),
        ({"seed": True}, "TrainConfig.seed"),
        ({"w_role_helper": 0.0}, "TrainConfig.w_role_helper"),
        ({"sharing_period": -1}, "TrainConfig.sharing_period"),
        ({"pnn_max_per_class": 100}, "TrainConfig.pnn_max_per_class"),
        ({"pnn_loss_min": 0.0}, "TrainConfig.pnn_loss_min"),
        ({"pnn_loss_max": 2048.0}, "TrainConfig.pnn_loss_max"),
        ({"pnn_loss_min": 2.0, "pnn_loss_max": 1.0}, "TrainConfig.pnn_loss_min"),
    ],
)
def test_validation_names_the_field(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrainConfig(**kwargs)
