"""Golden model of csrc/batch.{h,c}: features, rule strengths and skill commands for B worlds."""

from __future__ import annotations

from collections.abc import Sequence

from engine_c.golden.ballfilter import SPEED_LIMIT
from engine_c.golden.engine import Engine
from engine_c.golden.features import Ball, mirosot_features_all
from engine_c.golden.fis import fis_fire
from engine_c.golden.fixed import q16_clamp, q16_round_to_int
from engine_c.golden.frame import (
    GS_PLAY,
    GS_STOP,
    ROBOTS,
    Frame,
    Robot,
    mirosot_frame_sanitize,
)
from engine_c.golden.keeper import mirosot_keeper_wheels
from engine_c.golden.motion import Stuck, mirosot_motion_limit, mirosot_stuck_apply
from engine_c.golden.policy import PARAM_RULE_PRUNE
from engine_c.golden.setplay import mirosot_setplay_wheels
from engine_c.golden.skills import (
    RECOVER_FRAMES,
    RECOVER_SPEED,
    STUCK_FRAMES,
    STUCK_MOVE,
    World,
    mirosot_skill_wheels,
)

Ints = Sequence[int]


def load_world(
    ball: Ints, ball_v: Ints, ours: Sequence[Ints], theirs: Sequence[Ints], game_state: int
) -> tuple[Frame, Ball]:
    """One world: ball (3,), ball_v (2,), ours/theirs (5, 4) rows of raw int32."""
    raw = Frame(
        ball_seen=int(ball[0]), ball_x=int(ball[1]), ball_y=int(ball[2]),
        ours=[Robot(*(int(v) for v in r)) for r in ours],
        theirs=[Robot(*(int(v) for v in r)) for r in theirs],
        game_state=int(game_state), frame=0,
    )  # fmt: skip
    f = mirosot_frame_sanitize(raw)
    vx = q16_clamp(int(ball_v[0]), -SPEED_LIMIT, SPEED_LIMIT) if f.ball_seen else 0
    vy = q16_clamp(int(ball_v[1]), -SPEED_LIMIT, SPEED_LIMIT) if f.ball_seen else 0
    return f, Ball(f.ball_x, f.ball_y, vx, vy)


def mirosot_batch_features(e: Engine, ball, ball_v, ours, theirs) -> list[list[list[int]]]:
    out = []
    for i in range(len(ball)):
        f, b = load_world(ball[i], ball_v[i], ours[i], theirs[i], GS_PLAY)
        out.append([feat.s for feat in mirosot_features_all(e.fp, f, b)])
    return out


def mirosot_batch_rule_strengths(e: Engine, s: Sequence[Ints]) -> list[list[int]]:
    return [fis_fire(e.tables, list(si), e.tables.params[PARAM_RULE_PRUNE]).alpha_bar for si in s]


def mirosot_batch_skill_commands(
    e: Engine, ball, ball_v, ours, theirs, actions, game_state=None, prev=None, stuck=None
) -> list[list[list[int]]]:
    """stuck: None, or the (B, 5, 5) state rows [ax, ay, still, recover, dir] of the stuck
    detector (batch.h), a mutable nested list updated in place."""
    out = []
    for i in range(len(ball)):
        gs = GS_PLAY if game_state is None else int(game_state[i])
        f, b = load_world(ball[i], ball_v[i], ours[i], theirs[i], gs)
        w = World(frame=f, ball=b, fp=e.fp, sp=e.sp)
        q = []
        for r in range(ROBOTS):
            if f.game_state == GS_STOP:
                q.append((0, 0))
            elif f.game_state != GS_PLAY:
                q.append(mirosot_setplay_wheels(w, f.game_state, r))
            elif r == 0:
                q.append(mirosot_keeper_wheels(w))
            else:
                q.append(mirosot_skill_wheels(w, r, int(actions[i][r])))
        if stuck is not None and f.game_state != GS_STOP:  # the step's stuck detector
            v = e.sp.v
            for r in range(ROBOTS):
                row = stuck[i][r]
                st = Stuck(ax=int(row[0]), ay=int(row[1]), still=int(row[2]),
                           recover=int(row[3]), dir=int(row[4]))
                pushed = [int(prev[i][r][0]), int(prev[i][r][1])] if prev is not None else [0, 0]
                wr = list(q[r])
                mirosot_stuck_apply(st, f.ours[r], pushed, q16_round_to_int(v[STUCK_FRAMES]),
                                    v[STUCK_MOVE], q16_round_to_int(v[RECOVER_FRAMES]),
                                    v[RECOVER_SPEED], wr)
                q[r] = (wr[0], wr[1])
                row[:] = [st.ax, st.ay, st.still, st.recover, st.dir]
        world = []
        for r in range(ROBOTS):
            row = []
            for k in range(2):
                before = int(prev[i][r][k]) if prev is not None else 0
                accel = e.accel_limit if prev is not None else e.wheel_limit
                v = mirosot_motion_limit(q[r][k], before, e.wheel_limit, accel)
                row.append(0 if f.game_state == GS_STOP else v)
            world.append(row)
        out.append(world)
    return out
