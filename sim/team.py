"""The `Team` protocol: anything that turns a team's vision frame into wheel commands.

A team sees the world in its own field frame (own goal at -x, see
docs/contracts.md) and answers with wheel velocities for its five robots in
mm/s, batched over the matches of a world. Scripted opponents
(`sim.opponents`) are teams; later the C engine is one too.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from sim.vision import VisionFrame

# The game-state codes of docs/contracts.md that the scripted teams need.
STATE_STOP = 0
STATE_PLAY = 1
NO_ACTION = 0  # action label "no decision" (docs/contracts.md)


@runtime_checkable
class Team(Protocol):
    """A decision maker for one side of a batch of matches."""

    name: str

    def reset(self, batch: int, seed: int) -> None:
        """Forget all memory and prepare for `batch` matches; `seed` fixes any randomness."""
        ...

    def act(self, frame: VisionFrame) -> np.ndarray:
        """Wheel commands `(B, 5, 2)` in mm/s (left, right) for the frame `(B, ...)` given."""
        ...


def last_actions(team: Team, batch: int) -> np.ndarray:
    """The team's action labels `(B, 5)` of its last `act`, or all `NO_ACTION` if it has none.

    A team may expose a `last_actions` attribute (action numbers 0..6 of
    docs/contracts.md); the replay shows them per robot.
    """
    labels = getattr(team, "last_actions", None)
    if labels is None:
        return np.zeros((batch, 5), dtype=np.int8)
    labels = np.asarray(labels)
    if labels.shape != (batch, 5):
        raise ValueError(
            f"team {team.name!r}: last_actions has shape {labels.shape}, expected {(batch, 5)}"
        )
    return labels.astype(np.int8)


class StillTeam:
    """Sends zero wheel speeds to every robot: the robots only move when pushed."""

    name = "still"

    def __init__(self) -> None:
        self._batch = 0

    def reset(self, batch: int, seed: int) -> None:
        self._batch = batch

    def act(self, frame: VisionFrame) -> np.ndarray:
        return np.zeros((frame.game_state.shape[0], 5, 2))
