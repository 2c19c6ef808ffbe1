"""`mirosot eval`: short matches with the C engine as on site; JSON keys and ranges,
determinism for a seed, `--tables default` and `expert`, the engine team, bad input."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

import engine_c
from host_trainer.evaluation.evaluate import play_evaluation, resolve_opponents
from mirosot.cli import main
from sim.engine_team import EngineTeam
from sim.match import play_match
from sim.team import Team

KEYS = {"goals_for", "goals_against", "goal_diff_per_match", "win_rate", "possession",
        "ball_in_opponent_half", "prediction_accuracy", "success"}


def _eval_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert main(["eval", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_default_tables_json(capsys: pytest.CaptureFixture[str]) -> None:
    out = _eval_json(capsys, "--tables", "default", "--opponent", "tier1", "--matches", "2",
                     "--seed", "3", "--seconds", "10")
    assert out["tables_sha256"] == hashlib.sha256(engine_c.default_tables()).hexdigest()
    assert out["matches"] == 2 and out["seed"] == 3 and set(out["opponents"]) == {"tier1"}
    m = out["opponents"]["tier1"]
    assert KEYS <= set(m) and set(m["success"]) == {"clear", "intercept", "shoot", "pass"}
    for key in ("win_rate", "possession", "ball_in_opponent_half"):
        assert 0.0 <= m[key] <= 1.0
    for v in m["success"].values():
        assert v is None or 0.0 <= v <= 1.0
    assert m["goal_diff_per_match"] == (m["goals_for"] - m["goals_against"]) / 2
    # the default table (expert rules + learned.rules, a vote) stores no PNN sample
    assert m["prediction_accuracy"] is None
    assert m["decisions"] > 0 and sum(m["attempts"].values()) > 0
    assert set(m["attempts"]) == set(m["attempts_discarded"]) == set(m["success"])


def test_expert_tables_are_the_rule_base_alone(capsys: pytest.CaptureFixture[str]) -> None:
    """`--tables expert` plays expert.rules without the shipped learned rules."""
    from sim.engine_team import expert_tables

    out = _eval_json(capsys, "--tables", "expert", "--opponent", "tier1", "--matches", "1",
                     "--seed", "3", "--seconds", "4")
    assert out["tables_sha256"] == hashlib.sha256(expert_tables()).hexdigest()
    assert expert_tables() != engine_c.default_tables()  # the shipped team changes rules


@pytest.mark.slow
def test_same_seed_same_result_other_seed_other_play(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    args = ["--opponent", "tier3", "--matches", "1", "--seconds", "10"]
    a = _eval_json(capsys, *args, "--seed", "7")
    b = _eval_json(capsys, *args, "--seed", "7")
    c = _eval_json(capsys, *args, "--seed", "8")
    assert a == b
    assert a["opponents"] != c["opponents"]


def test_exported_tables_and_all_opponents(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from test_trainer_export import make_run

    run = tmp_path / "run"
    make_run(run, m=1)
    table = tmp_path / "team.bin"
    assert main(["export", str(run), "--out", str(table)]) == 0
    capsys.readouterr()
    quant = tmp_path / "q.json"
    out = _eval_json(capsys, "--tables", str(table), "--opponent", "all", "--matches", "1",
                     "--seconds", "5", "--quantize-report", str(quant))
    assert list(out["opponents"]) == ["tier1", "tier2", "tier3", "tier4"]
    assert out["tables_sha256"] == hashlib.sha256(table.read_bytes()).hexdigest()
    for m in out["opponents"].values():
        assert m["prediction_accuracy"] is not None and 0.0 <= m["prediction_accuracy"] <= 1.0
    q = json.loads(quant.read_text())
    assert q["decisions"] > 0 and q["agreement_given_posteriors"] >= 0.99


def test_table1_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "--opponent", "tier2", "--matches", "1", "--seconds", "3"]) == 0
    text = capsys.readouterr().out
    assert "Table 1" in text and "tier2" in text and "Intercept" in text


def test_bad_input_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "--tables", str(tmp_path / "missing.bin"), "--seconds", "1"]) == 2
    assert "does not exist" in capsys.readouterr().err
    broken = tmp_path / "broken.bin"
    broken.write_bytes(engine_c.default_tables()[:-7])
    assert main(["eval", "--tables", str(broken), "--seconds", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mirosot eval:") and "code -2" in err  # the loader's ERR_TRUNCATED
    assert main(["eval", "--opponent", "tier9", "--seconds", "1"]) == 2
    assert main(["eval", "--matches", "0", "--seconds", "1"]) == 2
    assert main(["eval", "--opponent", "tier1", "--seconds", "-3"]) == 2
    with pytest.raises(ValueError):
        resolve_opponents("")


def test_engine_team_plays_as_on_site() -> None:
    """One engine per match; match b's commands are what a lone engine answers to b's
    frames; last_actions feed the replay."""
    team = EngineTeam(record_decisions=True)
    assert isinstance(team, Team)
    res = play_match(team, "tier1", seconds=4.0, seed=2, batch=2)
    assert res.recording is not None and len(res.recording) == res.frames
    labels = np.array(res.recording.actions)[:, 0, 1:5]
    assert labels.max() >= 1 and labels.max() <= 6  # field players' actions shown
    assert np.all(np.array(res.recording.actions)[:, 0, 0] == 0)  # the keeper: no decision
    log = team.log.arrays()
    assert set(log["match"].tolist()) == {0, 1}
    # a decision's recorded actions are the engine's policy on its recorded state
    assert np.all((log["actions"] >= 0) & (log["actions"] <= 6))
    assert np.all(log["states"] >= 0.0) and np.all(log["states"] <= 1.0)


def test_engine_team_matches_lone_engines() -> None:
    from sim.vision import VisionFrame

    rng = np.random.default_rng(0)
    team = EngineTeam()
    team.reset(3, 0)
    lone = [engine_c.Engine() for _ in range(3)]
    for _ in range(12):
        ours = np.concatenate((np.ones((3, 5, 1)), rng.uniform(-900, 900, (3, 5, 2)),
                               rng.uniform(-3, 3, (3, 5, 1))), axis=2)
        theirs = ours[:, ::-1].copy()
        ball = np.concatenate((np.ones((3, 1)), rng.uniform(-900, 900, (3, 2))), axis=1)
        frame = VisionFrame(ball, ours, theirs, np.ones(3, dtype=np.int64))
        got = team.act(frame)
        for b in range(3):
            assert np.array_equal(got[b], lone[b].step(ball[b], ours[b], theirs[b], 1))
            assert np.array_equal(team.last_actions[b], lone[b].last_actions)
    with pytest.raises(ValueError):
        team.act(VisionFrame(ball[:2], ours[:2], theirs[:2], np.ones(2, dtype=np.int64)))


def test_play_evaluation_counts_add_up() -> None:
    run = play_evaluation(engine_c.default_tables(), "tier4", 2, 11, seconds=8.0, record=True)
    m = run.metrics
    assert run.recording is not None and len(run.recording) == 8 * 60
    # the recording is match 0: its score never goes down and is match 0's share of the
    # totals; two matches give a win rate of 0, 1/2 or 1, at least 1/2 when match 0 won
    scores = np.array(run.recording.score)
    assert (np.diff(scores, axis=0) >= 0).all()
    assert scores[-1][0] <= m["goals_for"] and scores[-1][1] <= m["goals_against"]
    assert m["win_rate"] in (0.0, 0.5, 1.0)
    assert m["win_rate"] >= 0.5 or scores[-1][0] <= scores[-1][1]
    assert m["goal_diff_per_match"] == (m["goals_for"] - m["goals_against"]) / 2
    for name, v in m["success"].items():
        assert (v is None) == (m["attempts"][name] == 0)


@pytest.mark.slow
def test_same_result_however_the_matches_are_batched_or_spread() -> None:
    """Each match is seeded by (seed, its id) alone (sim/streams.py): the eval numbers of
    two opponents planned together in one batch, cut into batches of one match, and one
    opponent at a time over two processes are the same, key for key."""
    import host_trainer.evaluation.match_pool as pool
    from host_trainer.evaluation.evaluate import play_opponents

    tables = engine_c.default_tables()
    opponents = ["tier1", "expert"]
    together_runs = play_opponents(tables, opponents, 3, 4, 6.0, 1)
    together = {k: r.metrics for k, r in together_runs.items()}
    one_by_one = {}
    old = pool.MAX_CHUNK
    try:
        pool.MAX_CHUNK = 1
        one_by_one = {k: r.metrics for k, r in play_opponents(tables, opponents, 3, 4, 6.0,
                                                              1).items()}
    finally:
        pool.MAX_CHUNK = old
    spread = {k: play_evaluation(tables, k, 3, 4, 6.0, workers=2).metrics for k in opponents}
    text = json.dumps(together, sort_keys=True)
    assert text == json.dumps(one_by_one, sort_keys=True) == json.dumps(spread, sort_keys=True)
    assert together["tier1"]["decisions"] > 0
    # and the matches do differ from one another (not one match copied three times)
    states = together_runs["tier1"].log.arrays()
    assert not np.array_equal(states["states"][states["match"] == 0][:5],
                              states["states"][states["match"] == 1][:5])


def test_goal_diff_ci95_is_the_t_interval_of_the_per_match_differences() -> None:
    from host_trainer.evaluation.match_pool import mean_ci95, t_quantile_975

    low, high = mean_ci95(np.array([1.0, 2.0, 3.0]))
    half = 4.303 * 1.0 / np.sqrt(3.0)  # t(0.975, 2) * sd / sqrt(n)
    assert low == pytest.approx(2.0 - half) and high == pytest.approx(2.0 + half)
    assert mean_ci95(np.array([1.0])) is None
    assert abs(t_quantile_975(31) - 2.0395) < 1e-3 and abs(t_quantile_975(120) - 1.9799) < 1e-3
    assert t_quantile_975(30) > t_quantile_975(31) > t_quantile_975(1000) > 1.96
    with pytest.raises(ValueError):
        t_quantile_975(0)
    m = play_evaluation(engine_c.default_tables(), "tier1", 3, 2, seconds=6.0).metrics
    diff = m["goal_diff_per_match"]
    assert m["goal_diff_ci95"][0] <= diff <= m["goal_diff_ci95"][1]
