"""Random numbers per match (sim/streams.py): a match draws the same in any batch."""

from __future__ import annotations

import numpy as np
import pytest

from sim.config import SimConfig, VisionConfig
from sim.opponents import Tier1
from sim.streams import MatchStreams
from sim.vision import VisionModel
from sim.world import World


def test_stream_rows_depend_on_the_match_id_only() -> None:
    big = MatchStreams(7, [0, 1, 2, 3], normals=3, uniforms=2, block=5)
    solo = MatchStreams(7, [2], normals=3, uniforms=2, block=3)  # another block size too
    rows_big = [big.next() for _ in range(11)]
    rows_solo = [solo.next() for _ in range(11)]
    for (n_b, u_b), (n_s, u_s) in zip(rows_big, rows_solo, strict=True):
        assert np.array_equal(n_b[2], n_s[0]) and np.array_equal(u_b[2], u_s[0])
    assert not np.array_equal(rows_big[0][0][0], rows_big[0][0][1])  # matches differ
    assert not np.array_equal(MatchStreams(8, [2], 3, 2).next()[0], rows_solo[0][0])  # seeds too
    solo.reset()
    assert np.array_equal(solo.next()[0], rows_solo[0][0])
    assert np.all((rows_big[0][1] >= 0.0) & (rows_big[0][1] < 1.0))


def test_stream_refuses_bad_sizes() -> None:
    with pytest.raises(ValueError):
        MatchStreams(0, [], 1, 1)
    with pytest.raises(ValueError):
        MatchStreams(0, [0], -1, 1)
    with pytest.raises(ValueError):
        VisionModel(VisionConfig(), 2, 0, match_ids=[0])


def test_vision_of_a_match_is_the_same_in_any_batch() -> None:
    """Match 3 of a batch of 5 and match 3 alone see the same noisy frames."""
    cfg = SimConfig()
    big_world, solo_world = World(cfg, 5, 0), World(cfg, 1, 0)
    big_world.reset()
    solo_world.reset()
    big = VisionModel(VisionConfig(), 5, 11)
    solo = VisionModel(VisionConfig(), 1, 11, match_ids=[3])
    for _ in range(4):
        f_big, g_big = big.observe(big_world)
        f_solo, g_solo = solo.observe(solo_world)
        for a, b in ((f_big, f_solo), (g_big, g_solo)):
            assert np.array_equal(a.ball[3], b.ball[0]) and np.array_equal(a.ours[3], b.ours[0])
            assert np.array_equal(a.theirs[3], b.theirs[0])
    assert not np.array_equal(f_big.ours[0], f_big.ours[3])


def test_tier1_waypoints_of_a_match_are_the_same_in_any_batch() -> None:
    big, solo = Tier1(), Tier1()
    big.reset(4, 5)
    solo.reset(1, 5, match_ids=[2])
    assert np.array_equal(big.waypoints[2], solo.waypoints[0])
    assert not np.array_equal(big.waypoints[0], big.waypoints[2])
