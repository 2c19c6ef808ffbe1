"""Match runner, statistics, tier measurement and the `mirosot sim` commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mirosot.cli import main
from sim.config import SimConfig
from sim.match import derive_seeds, play_match
from sim.stats import NOBODY, MatchStats
from sim.tiers import format_table, play_pairing


@pytest.fixture(scope="module")
def short_match():
    return play_match("tier4", "tier2", seconds=4.0, seed=7, batch=2)


def test_same_seed_gives_the_same_json_and_recording() -> None:
    first = play_match("tier3", "tier2", seconds=3.0, seed=11)
    second = play_match("tier3", "tier2", seconds=3.0, seed=11)
    assert first.to_json() == second.to_json()
    assert first.recording is not None and second.recording is not None
    for a, b in zip(first.recording.robots, second.recording.robots, strict=True):
        np.testing.assert_array_equal(a, b)


def test_another_seed_gives_another_match() -> None:
    first = play_match("tier3", "tier2", seconds=5.0, seed=1)
    second = play_match("tier3", "tier2", seconds=5.0, seed=2)
    assert first.recording is not None and second.recording is not None
    assert not np.array_equal(first.recording.robots[-1], second.recording.robots[-1])


def test_result_numbers_are_consistent(short_match) -> None:
    r = short_match
    assert r.frames == 4 * 60
    assert r.score.shape == (2, 2) and r.possession.shape == (2, 2)
    assert np.all((r.possession >= 0) & (r.possession <= 1))
    np.testing.assert_allclose(r.possession.sum(axis=1), 1.0)
    assert np.all(r.attack_half >= 0) and np.all(r.attack_half.sum(axis=1) <= 1.0 + 1e-12)
    assert np.all(r.possession_frames.sum(axis=1) <= r.frames)
    for b in range(2):
        goals = [e for e in r.events[b] if e.kind == "goal"]
        assert [sum(e.team == t for e in goals) for t in (0, 1)] == list(r.score[b])
    data = json.loads(r.to_json())
    assert data["home"] == "tier4" and data["away"] == "tier2" and len(data["matches"]) == 2
    assert data["matches"][0]["score"] == [int(v) for v in r.score[0]]
    assert r.recording is not None and len(r.recording) == r.frames


def test_kickoff_situation_is_an_event_and_goals_carry_the_score() -> None:
    r = play_match("tier4", "still", seconds=12.0, seed=0, batch=6)
    assert r.score[:, 0].sum() > 0, "tier4 should score against a team that never moves"
    assert r.score[:, 1].sum() == 0
    for events, score in zip(r.events, r.score, strict=True):
        goals = [e for e in events if e.kind == "goal"]
        if not goals:
            continue
        assert goals[-1].score == tuple(int(v) for v in score)
        kickoffs = [e for e in events if e.kind == "situation" and e.detail == "kickoff"
                    and e.time_s >= goals[0].time_s - 1e-9]
        assert len(kickoffs) == len(goals)  # each goal restarts with their kick-off
        assert all(k.team == 1 for k in kickoffs)


def test_full_match_plays_both_halves_and_finishes() -> None:
    config = SimConfig(half_seconds=1.0, placement_seconds=0.2)
    r = play_match("tier2", "tier1", seed=0, config=config)
    assert r.frames == 120
    assert r.recording is not None
    assert r.recording.half[0] == 0 and r.recording.half[-1] == 1


def test_perfect_vision_and_no_recording() -> None:
    r = play_match("tier1", "tier3", seconds=1.0, seed=0, record=False, perfect_vision=True)
    assert r.recording is None and r.frames == 60


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"seconds": 0.0}, "seconds"),
        ({"seconds": float("nan")}, "seconds"),
        ({"seconds": -3.0}, "seconds"),
        ({"batch": 0}, "batch"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_arguments_are_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        play_match("tier1", "tier2", **kwargs)


def test_unknown_team_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown team 'tier7'"):
        play_match("tier7", "tier2", seconds=1.0)


def test_seeds_are_derived_deterministically_and_differ() -> None:
    assert derive_seeds(5) == derive_seeds(5)
    assert len(set(derive_seeds(5))) == 4
    assert derive_seeds(5) != derive_seeds(6)


# --- statistics ------------------------------------------------------------------
def _touch(team0: bool, team1: bool) -> np.ndarray:
    touch = np.zeros((1, 2, 5), dtype=bool)
    touch[0, 0, 2] = team0
    touch[0, 1, 4] = team1
    return touch


def test_possession_follows_the_last_touch() -> None:
    stats = MatchStats(1)
    no = np.zeros(1, dtype=bool)
    yes = np.ones(1, dtype=bool)
    x = np.array([[100.0, -100.0]])
    stats.update(_touch(False, False), x, no, yes)
    assert stats.owner[0] == NOBODY
    stats.update(_touch(True, False), x, no, yes)  # team 0 touches
    stats.update(_touch(False, False), x, no, yes)  # still theirs
    stats.update(_touch(True, True), x, no, yes)  # both: no change
    stats.update(_touch(False, True), x, no, yes)  # team 1 takes it
    assert list(stats.possession_frames[0]) == [3, 1]
    stats.update(_touch(False, False), x, yes, yes)  # a referee restart: nobody
    assert stats.owner[0] == NOBODY
    np.testing.assert_allclose(stats.possession_share()[0], [0.75, 0.25])
    np.testing.assert_allclose(stats.attack_half_share()[0], [1.0, 0.0])


def test_finished_matches_are_not_counted() -> None:
    stats = MatchStats(2)
    active = np.array([True, False])
    stats.update(_touch(True, False).repeat(2, 0), np.zeros((2, 2)) + 1.0,
                 np.zeros(2, dtype=bool), active)
    assert list(stats.possession_frames[:, 0]) == [1, 0]
    assert list(stats.frames_per_match) == [1, 0]
    np.testing.assert_allclose(stats.possession_share()[1], [0.5, 0.5])


def test_stats_refuse_an_empty_batch() -> None:
    with pytest.raises(ValueError, match="batch"):
        MatchStats(0)


# --- tiers -------------------------------------------------------------------------
def test_pairing_counts_add_up() -> None:
    row = play_pairing("tier2", "tier1", matches=3, seconds=2.0, seed=0)
    assert row["strong_wins"] + row["draws"] + row["weak_wins"] == 3
    assert row["holds"] == (row["strong_goals"] > row["weak_goals"])
    table = format_table({"matches": 3, "seconds": 2.0, "seed": 0, "pairings": [row],
                          "ordering_holds": row["holds"]})
    assert "| tier2 | tier1 |" in table
    with pytest.raises(ValueError, match="matches"):
        play_pairing("tier2", "tier1", matches=0, seconds=1.0, seed=0)


# --- the command line ----------------------------------------------------------
def test_cli_match_writes_replay_and_json_deterministically(tmp_path: Path) -> None:
    args = ["sim", "match", "--home", "tier4", "--away", "tier2", "--seconds", "2",
            "--seed", "7"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    first = (tmp_path / "a" / "match.json").read_text()
    assert first == (tmp_path / "b" / "match.json").read_text()
    assert json.loads(first)["seed"] == 7
    html = (tmp_path / "a" / "replay.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<canvas" in html


def test_cli_render_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "frame.png"
    assert main(["sim", "render", "--seed", "1", "--time", "0.5", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv", [
    ["sim", "match", "--seconds", "-1", "--out", "x"],
    ["sim", "match", "--seed", "-2", "--out", "x"],
    ["sim", "render", "--time", "-1", "--out", "x.png"],
    ["sim", "tiers", "--matches", "0"],
    ["bench", "sim", "--repeats", "0"],
])
def test_cli_refuses_bad_numbers(argv: list[str], capsys: pytest.CaptureFixture) -> None:
    assert main(argv) == 2
    assert "must be" in capsys.readouterr().err


def test_cli_bench_quick_prints_one_json_object(capsys: pytest.CaptureFixture) -> None:
    assert main(["bench", "sim", "--json", "--quick", "--repeats", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    for key in ("physics_frames_per_s", "match_frames_per_s", "single_match_frames_per_s"):
        assert report[key] > 0
    assert set(report["scaling"]) == {"1", "4"}


@pytest.mark.slow
@pytest.mark.parametrize(("strong", "weak", "matches", "seconds"),
                         [("tier2", "tier1", 16, 30.0), ("tier4", "tier2", 8, 60.0)])
def test_tier_ordering_holds_where_it_is_decisive(strong: str, weak: str, matches: int,
                                                  seconds: float) -> None:
    """The claimed ordering on the pairings that decide it in a few short matches
    (benchmarks/tiers.md: tier2 beats tier1 53:3 over 20 x 120 s; tier4 is two steps
    above tier2); the adjacent organised tiers (tier3 / tier2, tier4 / tier3) are too
    close for a short test and are measured by `mirosot sim tiers` instead. A batch of
    matches costs about what one match does (the simulator's numpy work per frame), so
    tier2 / tier1 plays its 8 minutes of match time as 16 matches of 30 s (at seed 3: 12:0,
    9 wins to none; 8 x 60 s gave 10:0, 6 to none) at half the frames; tier4 / tier2 keeps
    8 x 60 s (7:0, 4 to none), where 16 x 30 s was closer (4:1, 4 to 1)."""
    row = play_pairing(strong, weak, matches=matches, seconds=seconds, seed=3)
    assert row["strong_goals"] > row["weak_goals"]
    assert row["strong_wins"] > row["weak_wins"]
