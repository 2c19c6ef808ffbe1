"""studies/reward_study: paired play of the expert rules and a rule change."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from host_trainer.method.config import TrainConfig
from studies.reward_study.reward_study import main, parse_changes, run_study

TINY = TrainConfig(seed=1, matches=2, trial_seconds=6.0, decision_frames=3,
                   n_joint_teammates=1, workers=1)


def test_parse_changes() -> None:
    assert parse_changes("255:shoot, 336:1,417:Mark") == {255: 1, 336: 1, 417: 6}
    for bad, why in [("", "no change"), ("255", "RULE:ACTION"), ("x:shoot", "integer"),
                     ("729:shoot", "outside"), ("3:kick", "not one of"), ("3:7", "not one of")]:
        with pytest.raises(ValueError, match=why):
            parse_changes(bad)


@pytest.fixture(scope="module")
def no_change() -> dict[str, Any]:
    """The study of a "change" of rule 255 to its own expert consequent."""
    from sim.engine_team import expert_consequents

    rule = 255
    return run_study(TINY, {rule: int(expert_consequents()[rule])}, "tier4", 2)


@pytest.mark.slow
def test_a_change_to_the_expert_consequent_changes_nothing(no_change: dict[str, Any]) -> None:
    """Both arms play the same trials: with no real change every number is equal, so a
    difference in the study comes from the change, not from the seeds."""
    same = no_change
    assert same["base_trials"] == same["changed_trials"]
    assert all(v["difference"] == 0.0 for v in same["paired"].values())
    assert same["base_trials"][0]["decisions"] > 0


@pytest.mark.slow
def test_a_real_change_plays_differently(no_change: dict[str, Any],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Every rule to clear: a team that only clears plays another game. The base arm is the
    expert team on the same trials as in the study above (the test above shows it plays
    the same every time), so it is taken from there and only the changed arm is played."""
    from sim.engine_team import expert_consequents
    from studies.reward_study import reward_study

    played = []
    real = reward_study.play_arm

    def play_arm(cfg: TrainConfig, consequents: np.ndarray, opponent: str,
                 trials: int) -> list[dict[str, Any]]:
        if np.array_equal(consequents, expert_consequents()):
            return copy.deepcopy(no_change["base_trials"])
        played.append(consequents)
        return real(cfg, consequents, opponent, trials)

    monkeypatch.setattr(reward_study, "play_arm", play_arm)
    result = run_study(TINY, {j: 5 for j in range(729)}, "tier4", 2)
    assert len(played) == 1 and (played[0] == 5).all()
    assert result["base_trials"] == no_change["base_trials"]
    assert result["base_trials"] != result["changed_trials"]
    assert set(result["paired"]["reward_per_decision"]) == {"base", "changed", "difference",
                                                             "difference_se"}


@pytest.mark.slow
def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "tiny.toml"
    cfg.write_text("seed = 1\nmatches = 2\ntrial_seconds = 5.0\ndecision_frames = 3\n"
                   "n_joint_teammates = 1\nworkers = 1\n")
    out = tmp_path / "r.json"
    assert main(["--change", "255:shoot", "--trials", "2", "--config", str(cfg),
                 "--json", str(out)]) == 0
    assert "reward_per_decision" in capsys.readouterr().out
    assert json.loads(out.read_text())["changes"] == {"255": "shoot"}
    assert main(["--change", "255:shoot", "--trials", "1", "--config", str(cfg)]) == 2
    assert main(["--change", "255:shoot", "--opponent", "self", "--config", str(cfg)]) == 2
    assert main(["--change", "255:shoot", "--config", str(tmp_path / "none.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
