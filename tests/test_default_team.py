"""host_trainer.tools.default_team (`mirosot default-team`): the shipped default team from
committed probe configs. Tried: tiny probe runs through the whole pipeline (with the
thresholds lowered so that rules change), a second call that only loads the finished
runs, --install into a temporary engine_c/data, and refusals (no probe configs, --jobs 0,
probe runs without the gated one, a learned.rules that does not compile)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import engine_c
from engine_c import make_default, rules
from engine_c.tables import read_tables
from host_trainer.tools import default_team
from host_trainer.tools.default_team import Probe, build_default_team, install_learned_rules

TINY = """seed = {seed}
matches = 2
trials = 3
trial_seconds = 6.0
decision_frames = 3
n_joint_teammates = 1
selection = "qmax"
initial_policy = "expert"
initial_q = -1000.0
initial_expert_q = 0.0
lr_start = 1e-9
lr_end = 1e-9
temperature_start = 0.001
temperature_end = 0.001
explore_hold = 4
probe_rate = 0.3
eval_period = 3
checkpoint_period = 1
workers = 1
curriculum = ["{opponent}"]
"""


def tiny_probes(root: Path) -> tuple[Probe, ...]:
    probes = []
    for seed, opponent in ((1, "expert"), (2, "tier4"), (3, "tier3")):
        path = root / f"probe_{opponent}.toml"
        path.write_text(TINY.format(seed=seed, opponent=opponent))
        probes.append(Probe(opponent, path))
    return tuple(probes)


@pytest.fixture
def shipped_paths(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """engine_c/data's learned.rules and default.bin redirected to a temporary folder."""
    data = tmp_path / "data"
    data.mkdir()
    monkeypatch.setattr(rules, "LEARNED_RULES_PATH", data / "learned.rules")
    monkeypatch.setattr(make_default, "DEFAULT_PATH", data / "default.bin")
    return data


@pytest.mark.slow
def test_pipeline_writes_the_team_and_resumes(tmp_path: Path, shipped_paths: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(default_team.EXPORT_OPTIONS, "t_min", 0.0)  # change most tested rules
    monkeypatch.setitem(default_team.EXPORT_OPTIONS, "guard_t", 0.0)
    monkeypatch.setitem(default_team.EXPORT_OPTIONS, "min_units", 2)  # tiny runs
    probes = tiny_probes(tmp_path)
    out = tmp_path / "team"
    log = open(tmp_path / "log.txt", "w")
    summary = build_default_team(out, jobs=2, probes=probes, log=log)
    team = summary["default_team"]
    assert [r["trials"] for r in team["probe_runs"]] == [3, 3, 3]
    assert team["rules_changed"] > 0 and not team["same_as_shipped"] and not team["installed"]
    assert json.loads((out / "team.json").read_text())["sha256"] == summary["sha256"]
    # learned.rules over the expert rules is exactly the exported table's policy
    text = (out / "learned.rules").read_text()
    cons = rules.compile_rules(text, base=make_default.expert_consequents())
    exported = read_tables((out / "team.bin").read_bytes()).consequents
    assert np.array_equal(cons, exported)
    assert text.count("\nif ") == team["rules_changed"]
    # a second call loads the finished runs (no retraining) and gives the same text
    again = build_default_team(out, jobs=1, probes=probes, log=log, install=True)
    assert all(r["resumed"] for r in again["default_team"]["probe_runs"])
    assert (out / "learned.rules").read_text() == text
    assert again["sha256"] == summary["sha256"]
    assert (shipped_paths / "learned.rules").read_text() == text
    installed = (shipped_paths / "default.bin").read_bytes()
    assert read_tables(installed).consequents.tolist() == cons.tolist()
    engine_c.Engine(installed)


def test_refusals(tmp_path: Path, shipped_paths: Path) -> None:
    probes = tiny_probes(tmp_path)
    with pytest.raises(ValueError, match="at least 1"):
        build_default_team(tmp_path / "a", jobs=0, probes=probes)
    with pytest.raises(ValueError, match="does not exist"):
        build_default_team(tmp_path / "b", jobs=1,
                           probes=(Probe("expert", tmp_path / "missing.toml"),))
    with pytest.raises(ValueError, match="include 'expert'"):
        build_default_team(tmp_path / "c", jobs=1, probes=probes[1:])
    with pytest.raises(rules.RuleError, match="line 2"):
        install_learned_rules("# header\nif s7 is S then shoot\n")
    assert not (shipped_paths / "learned.rules").exists()
    assert not (shipped_paths / "default.bin").exists()


def test_a_run_being_trained_is_not_trained_twice(tmp_path: Path) -> None:
    """A second writer of the same run (a worker left over from a killed call) is refused
    while the first holds the run's lock; a failed run is reported by name."""
    probes = tiny_probes(tmp_path)
    out = tmp_path / "team"
    with default_team.run_lock(out / "tier4"):
        with pytest.raises(ValueError, match="another process is training"):
            default_team.train_probe(str(probes[1].config), str(out / "tier4"))
        with pytest.raises(RuntimeError, match="tier4: another process"):
            default_team.train_probes(out, probes[1:2], jobs=2, log=open(os.devnull, "w"))
    assert not (out / "tier4" / "checkpoint.npz").exists()


def test_cli_reports_a_bad_jobs_count(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mirosot.cli import main

    assert main(["default-team", "--out", str(tmp_path / "t"), "--jobs", "0"]) == 2
    assert "at least 1" in capsys.readouterr().err


def test_shipped_default_is_the_expert_rules_with_the_learned_changes() -> None:
    """default.bin differs from the expert tables only in the learned rules' consequents
    (and their one-hot q rows); the trainer's baselines stay the expert rule base."""
    from sim.engine_team import expert_consequents, expert_tables

    shipped, expert = read_tables(engine_c.default_tables()), read_tables(expert_tables())
    changed = [j for j, _, _ in make_default.learned_changes()]
    assert np.array_equal(np.flatnonzero(shipped.consequents != expert.consequents), changed)
    assert np.array_equal(shipped.params_raw, expert.params_raw)
    assert np.array_equal(expert.consequents, expert_consequents())
