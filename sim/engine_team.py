"""The C engine as a `sim.team.Team`: one `engine_c.Engine` per match of the batch.

Each match's engine gets that match's vision frame exactly as the match computer
would hand it over on site (`Engine.step(ball, ours, theirs, game_state)`, the
engine's own frame counter, one step per frame), so an evaluation match plays the
on-site code path: ball filter, roles, features, PNN, policy, keeper, skills,
set plays, motion limits.

With `record_decisions=True` the team keeps every decision the engines take: the
match, the frame, the four field players' state variables s1..s6 (the engine's Q16
values as floats), their validity, the PNN posteriors and the actions chosen. The
quantisation report and the prediction accuracy are computed from these records.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from sim.vision import VisionFrame

Q16 = 65536.0


@dataclass
class DecisionLog:
    """Decisions of the engines, one row per (match, decision)."""

    match: list[int] = field(default_factory=list)
    frame: list[int] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)  # (4, 6) float
    valid: list[np.ndarray] = field(default_factory=list)  # (4,) bool
    posteriors: list[np.ndarray] = field(default_factory=list)  # (4, 6) float
    actions: list[np.ndarray] = field(default_factory=list)  # (4,) int, robots 1..4

    def __len__(self) -> int:
        return len(self.match)

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as arrays: match (N,), frame (N,), states (N,4,6), valid (N,4),
        posteriors (N,4,6), actions (N,4)."""
        n = len(self)
        return {
            "match": np.array(self.match, dtype=np.int64),
            "frame": np.array(self.frame, dtype=np.int64),
            "states": np.array(self.states).reshape(n, 4, 6),
            "valid": np.array(self.valid, dtype=bool).reshape(n, 4),
            "posteriors": np.array(self.posteriors).reshape(n, 4, 6),
            "actions": np.array(self.actions, dtype=np.int64).reshape(n, 4),
        }


def joined_arrays(logs: list[DecisionLog]) -> dict[str, np.ndarray]:
    """The logs' `arrays()` one after another (an empty log's shapes when there are none)."""
    parts = [log.arrays() for log in logs] or [DecisionLog().arrays()]
    return {k: np.concatenate([a[k] for a in parts]) for k in parts[0]}


def decided_pairs(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """(N, 4) mask of the (decision, field player) pairs of `arrays()` that took an
    action 1..6 (a player the engine did not see, or that did not decide, has 0)."""
    acts = arrays["actions"]
    return arrays["valid"] & (acts >= 1) & (acts <= 6)


def _engine_struct(engine: object) -> object:
    """The engine_t behind an `engine_c.Engine` (its cffi struct).

    The wrapper exposes actions and features; the PNN posteriors and the decision frame
    live in engine_t (engine.h) and are read from there (asked for as public
    properties in the report to the lead).
    """
    struct = getattr(engine, "_engine", None)
    if struct is None:
        raise TypeError("EngineTeam needs engine_c.Engine (the C engine) to read its decisions")
    return struct


class EngineTeam:
    """Our team run by the C engine, one engine per match (see the module docstring)."""

    def __init__(self, tables: bytes | str | Path | None = None, name: str = "engine",
                 record_decisions: bool = False) -> None:
        import engine_c

        self.name = name
        self._tables = bytes(engine_c.default_tables() if tables is None else (
            Path(tables).read_bytes() if isinstance(tables, str | Path) else tables))
        engine_c.Engine(self._tables)  # refuse bad tables here, with the engine's message
        self.record_decisions = record_decisions
        self.engines: list[object] = []
        self.log = DecisionLog()
        self.last_actions = np.zeros((0, 5), dtype=np.int64)
        self._last_decision: list[int] = []

    @property
    def tables(self) -> bytes:
        return self._tables

    def reset(self, batch: int, seed: int) -> None:
        """Fresh engines for `batch` matches (the engine draws no random numbers: `seed` is
        unused, as on site)."""
        import engine_c

        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ValueError(f"batch must be a positive integer, got {batch!r}")
        self.engines = [engine_c.Engine(self._tables) for _ in range(batch)]
        self.log = DecisionLog()
        self.last_actions = np.zeros((batch, 5), dtype=np.int64)
        self._last_decision = [-1] * batch

    def act(self, frame: VisionFrame) -> np.ndarray:
        b = frame.batch
        if b != len(self.engines):
            raise ValueError(f"frame batch {b} != the {len(self.engines)} engines of reset()")
        out = np.empty((b, 5, 2))
        for i, eng in enumerate(self.engines):
            out[i] = eng.step(frame.ball[i], frame.ours[i], frame.theirs[i],  # type: ignore[attr-defined]
                              int(frame.game_state[i]))
            self.last_actions[i] = eng.last_actions  # type: ignore[attr-defined]
            if self.record_decisions:
                self._note_decision(i, eng)
        return out

    def _note_decision(self, match: int, eng: object) -> None:
        e = _engine_struct(eng)
        roles = e.roles  # type: ignore[attr-defined]
        if not roles.decided:
            return
        when = int(roles.last_decision)
        if when == self._last_decision[match]:
            return
        self._last_decision[match] = when
        feats = e.features  # type: ignore[attr-defined]
        post = e.posteriors  # type: ignore[attr-defined]
        self.log.match.append(match)
        self.log.frame.append(when)
        self.log.states.append(np.array([[feats[i].s[k] for k in range(6)]
                                         for i in range(4)]) / Q16)
        self.log.valid.append(np.array([bool(feats[i].valid) for i in range(4)]))
        self.log.posteriors.append(np.array([[post[i][k] for k in range(6)]
                                             for i in range(4)]) / Q16)
        self.log.actions.append(np.array(self.last_actions[match, 1:5], dtype=np.int64))


# --- engine-run opponents: the expert rule base, self-play snapshots, any table file --------

TABLES_PREFIX = "tables:"


def expert_consequents() -> np.ndarray:
    """(729,) the expert rule base's consequent action (1..6) of every rule, compiled now
    from engine_c/data/expert.rules (engine_c.make_default). Not the shipped default.bin,
    which is itself a learned team."""
    from engine_c.make_default import expert_consequents as compiled

    return compiled().astype(np.int64)


def expert_tables() -> bytes:
    """The expert team's tables, compiled from expert.rules as engine_c/make_default.py
    does (one-hot q values, q-max selection). Not engine_c/data/default.bin: the packaged
    default is the learned team (expert.rules with learned.rules over it), the expert
    opponent stays the rule base."""
    from engine_c.make_default import expert_table_bytes

    return expert_table_bytes()


def opponent_team(spec: str, limits: object, fps: float,
                  self_tables: bytes | None = None) -> object:
    """A `sim.team.Team` for an opponent name: tier1..tier4 (scripted, sim.opponents),
    'expert' (the expert rule base on the C engine), 'self' (the C engine on
    `self_tables`, a frozen snapshot of the learner) or 'tables:PATH' (the C engine on
    the table file PATH). The engine-run ones play the away side from their own view."""
    from sim.opponents import make_team

    if spec == "expert":
        return EngineTeam(expert_tables(), name="expert")
    if spec == "self":
        if self_tables is None:
            raise ValueError("the 'self' opponent needs the snapshot tables (self_tables)")
        return EngineTeam(self_tables, name="self")
    if spec.startswith(TABLES_PREFIX):
        path = Path(spec[len(TABLES_PREFIX):])
        if not path.is_file():
            raise ValueError(f"opponent table file {path} does not exist")
        return EngineTeam(path, name=spec)
    return make_team(spec, limits=limits, fps=fps)
