"""Random numbers per match: match i's draws depend on its own seed only.

A batch of matches draws from one `MatchStreams`: each match has its own numpy Generator
(seeded from the run seed and the match's id), and every frame takes the next row of
`normals` standard normals and `uniforms` uniforms [0, 1) of each match. So a match
plays the same whatever batch it runs in, wherever the batch is split (worker
processes, evaluation chunks). The rows are drawn `block` frames at a time, one call
per match per block, so the per-frame cost does not grow with Python calls per match.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def match_seed(seed: int, match_id: int) -> np.random.SeedSequence:
    """The seed sequence of match `match_id` of a batch seeded `seed`."""
    return np.random.SeedSequence([int(seed), int(match_id)])


class MatchStreams:
    """Per-match rows of normals and uniforms, one row per `next()` (see the module doc)."""

    def __init__(self, seed: int, match_ids: Sequence[int], normals: int, uniforms: int,
                 block: int = 256) -> None:
        if normals < 0 or uniforms < 0 or block < 1:
            raise ValueError("normals and uniforms must be >= 0 and block >= 1")
        self.seed = int(seed)
        self.match_ids = [int(m) for m in match_ids]
        if not self.match_ids:
            raise ValueError("a stream needs at least one match")
        self.normals, self.uniforms, self.block = int(normals), int(uniforms), int(block)
        self.reset()

    @property
    def batch(self) -> int:
        return len(self.match_ids)

    def reset(self) -> None:
        """Restart every match's stream from its seed."""
        # two generators per match, normals and uniforms apart, so that the rows do not
        # depend on the block size either
        self._gens = [[np.random.Generator(np.random.PCG64(s))
                       for s in match_seed(self.seed, m).spawn(2)] for m in self.match_ids]
        self._pos = self.block  # empty: the next call draws a block

    def _refill(self) -> None:
        b, k = self.batch, self.block
        self._n = np.empty((b, k, self.normals))
        self._u = np.empty((b, k, self.uniforms))
        for i, (g_normal, g_uniform) in enumerate(self._gens):
            self._n[i] = g_normal.standard_normal((k, self.normals))
            self._u[i] = g_uniform.random((k, self.uniforms))
        self._pos = 0

    def next(self) -> tuple[np.ndarray, np.ndarray]:
        """(B, normals) standard normals and (B, uniforms) uniforms of this frame."""
        if self._pos >= self.block:
            self._refill()
        k = self._pos
        self._pos += 1
        return self._n[:, k], self._u[:, k]
