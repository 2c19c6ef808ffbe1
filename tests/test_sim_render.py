"""PNG rendering and the self-contained HTML replay."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from engine_c import field
from sim.match import Recording, play_match
from sim.render import field_outline, render_png, render_rgb, robot_corners
from sim.replay_html import ACTION_NAMES, replay_html, write_replay


def kickoff_poses() -> np.ndarray:
    robots = np.zeros((2, 5, 3))
    robots[0, :, 0] = [-1000, -700, -500, -300, -150]
    robots[1, :, 0] = [1000, 700, 500, 300, 150]
    robots[:, :, 1] = [0, 250, -250, 150, -150]
    robots[1, :, 2] = np.pi
    return robots


def shoelace(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_field_outline_is_to_scale() -> None:
    expected = (field.FIELD_LENGTH * field.FIELD_WIDTH - 4 * field.CORNER_TRIANGLE**2 / 2
                + 2 * field.GOAL_WIDTH * field.GOAL_DEPTH)
    assert shoelace(field_outline()) == pytest.approx(expected)


def test_robot_squares_have_the_rules_size_and_rotate() -> None:
    pose = np.array([100.0, -50.0, 0.3])
    corners = robot_corners(pose)
    sides = np.hypot(*(corners - np.roll(corners, 1, axis=0)).T)
    np.testing.assert_allclose(sides, field.ROBOT_SIZE)
    np.testing.assert_allclose(corners.mean(axis=0), pose[:2])
    front = corners[[0, 3]].mean(axis=0) - pose[:2]  # the face the heading points through
    assert np.arctan2(front[1], front[0]) == pytest.approx(0.3)


def _orange_centroid(image: np.ndarray) -> np.ndarray:
    r, g, b = (image[..., k].astype(int) for k in range(3))
    orange = (r > 230) & (g > 100) & (g < 160) & (b < 60)
    ys, xs = np.nonzero(orange)
    assert xs.size > 0, "the ball is not drawn"
    return np.array([xs.mean(), ys.mean()])


def test_ball_is_drawn_where_it_is() -> None:
    robots = kickoff_poses()
    left = _orange_centroid(render_rgb(robots, np.array([-600.0, 300.0])))
    right = _orange_centroid(render_rgb(robots, np.array([600.0, 300.0])))
    low = _orange_centroid(render_rgb(robots, np.array([600.0, -300.0])))
    assert right[0] - left[0] > 100  # +x is to the right
    assert low[1] - right[1] > 50  # +y is up (image rows grow downward)


def test_both_team_colours_appear() -> None:
    image = render_rgb(kickoff_poses(), np.zeros(2)).astype(int)
    blue = (image[..., 2] > 180) & (image[..., 0] < 60)
    yellow = (image[..., 0] > 220) & (image[..., 1] > 170) & (image[..., 2] < 60)
    assert blue.sum() > 200 and yellow.sum() > 200


def test_render_png_writes_a_png(tmp_path: Path) -> None:
    out = render_png(tmp_path / "f.png", kickoff_poses(), np.zeros(2), title="kick-off")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_robot_array_is_refused() -> None:
    with pytest.raises(ValueError, match=r"\(2, 5, 3\)"):
        render_rgb(np.zeros((5, 3)), np.zeros(2))


# --- HTML replay -------------------------------------------------------------------
@pytest.fixture(scope="module")
def recording() -> Recording:
    result = play_match("tier4", "tier3", seconds=4.0, seed=5)
    assert result.recording is not None
    return result.recording


def _payload(html: str) -> dict:
    match = re.search(r'<script type="application/json" id="match-data">(.*?)</script>', html,
                      re.S)
    assert match, "the frames are not embedded"
    return json.loads(match.group(1))


def test_replay_is_self_contained_with_controls(recording: Recording) -> None:
    html = replay_html(recording, title="tier4 vs tier3")
    assert "<canvas" in html and 'id="play"' in html and 'type="range"' in html
    assert 'id="speed"' in html
    assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", html)  # nothing external
    data = _payload(html)
    assert len(data["frames"]) == len(recording)
    assert data["home"] == "tier4" and data["away"] == "tier3"
    assert data["field"]["half_length"] == field.HALF_LENGTH


def test_replay_frames_match_the_recording(recording: Recording) -> None:
    data = _payload(replay_html(recording, stride=2))
    assert len(data["frames"]) == (len(recording) + 1) // 2
    t, half, score, ball, robots, actions, situation = data["frames"][1]
    k = 2
    assert t == pytest.approx(recording.time_s[k], abs=1e-3)
    assert ball == [round(v) for v in recording.ball[k]]
    pose = recording.robots[k][1, 4]
    assert robots[1][12:15] == [round(pose[0]), round(pose[1]), round(pose[2] * 100)]
    assert len(actions) == 10 and situation == recording.situation[k]


def test_replay_carries_action_labels(recording: Recording) -> None:
    data = _payload(replay_html(recording))
    assert data["actions_present"]  # the scripted teams label their robots' actions
    assert data["action_names"] == ACTION_NAMES
    used = {a for frame in data["frames"] for a in frame[5]}
    assert used <= set(range(len(ACTION_NAMES))) and used - {0}


def test_replay_escapes_script_breaking_names(tmp_path: Path) -> None:
    rec = Recording(60.0, "</script><b>", "away")
    rec.robots.append(kickoff_poses())
    rec.ball.append(np.zeros(2))
    rec.score.append(np.zeros(2, dtype=int))
    rec.time_s.append(0.0)
    rec.half.append(0)
    rec.situation.append("play")
    rec.actions.append(np.zeros((2, 5), dtype=int))
    html = write_replay(rec, tmp_path / "r.html").read_text()
    assert "</script><b>" not in html
    assert _payload(html)["home"] == "</script><b>"


def test_empty_recording_is_refused() -> None:
    with pytest.raises(ValueError, match="no frames"):
        replay_html(Recording(60.0, "a", "b"))
    with pytest.raises(ValueError, match="stride"):
        Recording(60.0, "a", "b").compact(0)
