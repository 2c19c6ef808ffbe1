"""studies/reward_study: paired play of the expert rules and a rule change."""

from __future__ import annotations

import json
from pathlib import Path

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


@pytest.mark.slow
def test_a_change_to_the_expert_consequent_changes_nothing() -> None:
    """Both arms play the same trials: with no real change every number is equal, so a
    difference in the study comes from the change, not from the seeds."""
    from sim.engine_team import expert_consequents

    rule = 255
    same = run_study(TINY, {rule: int(expert_consequents()[rule])}, "tier4", 2)
    assert same["base_trials"] == same["changed_trials"]
    assert all(v["difference"] == 0.0 for v in same["paired"].values())
    assert same["base_trials"][0]["decisions"] > 0


@pytest.mark.slow
def test_a_real_change_plays_differently() -> None:
    # every rule to clear: a team that only clears plays another game
    result = run_study(TINY, {j: 5 for j in range(729)}, "tier4", 2)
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
