"""Golden model of csrc/engine.{h,c}: engine_t and the whole-team step."""

from __future__ import annotations

from dataclasses import dataclass, field

from engine_c.golden.ballfilter import (
    BallFilter,
    mirosot_ballfilter_reset,
    mirosot_ballfilter_update,
)
from engine_c.golden.features import Ball, FeatureParams, Features, mirosot_features_all
from engine_c.golden.fixed import q16_from_int, q16_round_to_int
from engine_c.golden.frame import (
    FIELD_PLAYERS,
    GS_PLAY,
    GS_STOP,
    ROBOTS,
    Frame,
    mirosot_frame_sanitize,
)
from engine_c.golden.keeper import (
    mirosot_keeper_hold_update,
    mirosot_keeper_release_wheels,
    mirosot_keeper_wheels,
)
from engine_c.golden.motion import Stuck, mirosot_motion_limit, mirosot_stuck_apply
from engine_c.golden.pnn import pnn_posteriors_team
from engine_c.golden.policy import mirosot_policy_decide
from engine_c.golden.roles import (
    Roles,
    mirosot_decision_due,
    mirosot_roles_reset,
    mirosot_roles_update,
)
from engine_c.golden.setplay import mirosot_setplay_wheels
from engine_c.golden.skills import (
    KEEPER_HOLD_FRAMES,
    POSTURE_W,
    RECOVER_FRAMES,
    RECOVER_SPEED,
    STUCK_FRAMES,
    STUCK_MOVE,
    SkillParams,
    World,
    mirosot_skill_params_resolve,
    mirosot_skill_wheels,
)
from engine_c.golden.tables import MAX_JOINT_TEAMMATES, TablesView, mirosot_tables_has_q

# MIROSOT_PARAM_* indices used here (tables.h)
P_TAU1, P_OFI_KAPPA, P_BALL_GAIN, P_REST, P_PERIOD, P_HYST = 6, 14, 17, 18, 19, 20
P_WHEEL, P_ACCEL, P_FRAME_PERIOD, P_SKILL0 = 23, 24, 25, 29


@dataclass
class Engine:
    tables: TablesView
    fp: FeatureParams = field(default_factory=FeatureParams)
    sp: SkillParams = field(default_factory=SkillParams)
    wheel_limit: int = 0
    accel_limit: int = 0
    period: int = 1
    hysteresis: int = 0
    filter_gain: int = 0
    frame_period: int = 0
    ball_filter: BallFilter = field(default_factory=BallFilter)
    roles: Roles = field(default_factory=Roles)
    last_state: int = GS_STOP
    actions: list[int] = field(default_factory=lambda: [0] * ROBOTS)
    features: list[Features] = field(default_factory=lambda: [Features() for _ in range(4)])
    posteriors: list[list[int]] = field(default_factory=lambda: [[0] * 6 for _ in range(4)])
    prev_wheel: list[list[int]] = field(default_factory=lambda: [[0, 0] for _ in range(ROBOTS)])
    stuck: list[Stuck] = field(default_factory=lambda: [Stuck() for _ in range(ROBOTS)])
    keeper_hold: int = 0


def mirosot_feature_params_from_tables(t: TablesView) -> FeatureParams:
    p = t.params
    return FeatureParams(*p[P_TAU1 : P_TAU1 + 8], *p[P_OFI_KAPPA : P_OFI_KAPPA + 3], p[P_REST], 0)


def mirosot_engine_init(t: TablesView) -> Engine:
    p = t.params
    e = Engine(tables=t)
    e.wheel_limit = max(q16_round_to_int(p[P_WHEEL]), 0)
    e.accel_limit = max(q16_round_to_int(p[P_ACCEL]), 0)
    e.period = max(q16_round_to_int(p[P_PERIOD]), 1)
    e.hysteresis = p[P_HYST]
    e.filter_gain = p[P_BALL_GAIN]
    e.frame_period = p[P_FRAME_PERIOD]
    e.sp = mirosot_skill_params_resolve(p[P_SKILL0 : P_SKILL0 + 48], q16_from_int(e.wheel_limit))
    e.fp = mirosot_feature_params_from_tables(t)
    e.fp.posture_w = e.sp.v[POSTURE_W]
    mirosot_engine_reset(e)
    return e


def mirosot_engine_reset(e: Engine) -> None:
    mirosot_ballfilter_reset(e.ball_filter)
    mirosot_roles_reset(e.roles)
    e.last_state = GS_STOP
    e.keeper_hold = 0
    e.actions = [0] * ROBOTS
    e.prev_wheel = [[0, 0] for _ in range(ROBOTS)]
    e.stuck = [Stuck() for _ in range(ROBOTS)]
    e.features = [Features() for _ in range(FIELD_PLAYERS)]
    e.posteriors = [[0] * 6 for _ in range(FIELD_PLAYERS)]


def mirosot_engine_decide(e: Engine, f: Frame, b: Ball) -> None:
    t = e.tables
    m = t.n_joint_teammates
    need_pnn = mirosot_tables_has_q(t) and m > 0
    mirosot_roles_update(e.roles, f, b, e.fp.posture_w, e.hysteresis)
    e.features = mirosot_features_all(e.fp, f, b)
    s_all = [v for feat in e.features for v in feat.s]
    # all four players' joint states in one pass over the samples (pnn_posteriors_team)
    e.posteriors = pnn_posteriors_team(t, s_all) if need_pnn else [[0] * 6 for _ in range(4)]
    for i in range(FIELD_PLAYERS):
        if not e.features[i].valid:
            e.actions[i + 1] = 0
            continue
        post: list[int] = []
        for j in range(FIELD_PLAYERS):
            if j != i and len(post) < 6 * MAX_JOINT_TEAMMATES:
                post.extend(e.posteriors[j])
        e.actions[i + 1] = mirosot_policy_decide(t, e.features[i].s, post)
    e.actions[0] = 0


def mirosot_engine_step(e: Engine, frame: Frame) -> list[list[int]]:
    f = mirosot_frame_sanitize(frame)
    gs = f.game_state
    mirosot_ballfilter_update(
        e.ball_filter, f.ball_seen, f.ball_x, f.ball_y, f.frame, e.filter_gain, e.frame_period
    )
    bf = e.ball_filter
    b = Ball(bf.x, bf.y, bf.vx, bf.vy)
    if gs != GS_PLAY:
        e.roles.decided = 0
        e.actions = [0] * ROBOTS
    if gs == GS_STOP:
        e.prev_wheel = [[0, 0] for _ in range(ROBOTS)]
        e.last_state = gs
        return [[0, 0] for _ in range(ROBOTS)]
    w = World(frame=f, ball=b, fp=e.fp, sp=e.sp)
    if gs == GS_PLAY:
        if mirosot_decision_due(e.roles, f.frame, e.period):
            mirosot_engine_decide(e, f, b)
        e.keeper_hold = mirosot_keeper_hold_update(e.keeper_hold, w)
        if e.keeper_hold >= q16_round_to_int(e.sp.v[KEEPER_HOLD_FRAMES]):
            wheels = [mirosot_keeper_release_wheels(w)]  # the 10 s holding rule
        else:
            wheels = [mirosot_keeper_wheels(w)]
        wheels += [mirosot_skill_wheels(w, i, e.actions[i]) for i in range(1, ROBOTS)]
    else:
        e.keeper_hold = 0
        wheels = [mirosot_setplay_wheels(w, gs, i) for i in range(ROBOTS)]
    v = e.sp.v
    wheels = [list(row) for row in wheels]
    for i in range(ROBOTS):  # stuck detector: may override with a recovery
        mirosot_stuck_apply(e.stuck[i], f.ours[i], e.prev_wheel[i],
                            q16_round_to_int(v[STUCK_FRAMES]), v[STUCK_MOVE],
                            q16_round_to_int(v[RECOVER_FRAMES]), v[RECOVER_SPEED], wheels[i])
    out = []
    for i in range(ROBOTS):
        row = []
        for k in range(2):
            v = mirosot_motion_limit(wheels[i][k], e.prev_wheel[i][k], e.wheel_limit, e.accel_limit)
            row.append(v)
            e.prev_wheel[i][k] = v
        out.append(row)
    e.last_state = gs
    return out
