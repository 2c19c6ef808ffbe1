"""Golden model of csrc/roles.{h,c}: keeper, active player with hysteresis, cadence."""

from __future__ import annotations

from dataclasses import dataclass

from engine_c.golden.features import Ball, mirosot_posture_cost
from engine_c.golden.fixed import INT32_MAX
from engine_c.golden.frame import ROBOTS, Frame

ROLE_KEEPER, ROLE_ACTIVE, ROLE_HELPER = 0, 1, 2
U32 = (1 << 32) - 1


@dataclass
class Roles:
    active: int = 0
    decided: int = 0
    last_decision: int = 0


def mirosot_roles_reset(r: Roles) -> None:
    r.active = r.decided = r.last_decision = 0


def mirosot_decision_due(r: Roles, frame: int, period: int) -> int:
    since = (frame - r.last_decision) & U32  # uint32_t subtraction wraps
    period = max(period, 1)
    if not r.decided:
        return 1
    return 1 if since >= period else 0


def mirosot_roles_update(
    r: Roles, f: Frame, ball: Ball, posture_w: int, hysteresis: int
) -> None:
    best, best_cost = 0, INT32_MAX
    cost = [INT32_MAX] * ROBOTS
    for i in range(1, ROBOTS):
        if not f.ours[i].seen:
            continue
        cost[i] = mirosot_posture_cost(f.ours[i], ball.x, ball.y, posture_w)
        if best == 0 or cost[i] < best_cost:
            best, best_cost = i, cost[i]
    if r.active < 1 or r.active >= ROBOTS or not f.ours[r.active].seen:
        r.active = best
    elif best != 0 and best != r.active and best_cost + hysteresis < cost[r.active]:
        r.active = best  # int64 sum in C: no overflow in Python either
    r.decided = 1
    r.last_decision = f.frame


def mirosot_role_of(r: Roles, robot: int) -> int:
    if robot == 0:
        return ROLE_KEEPER
    return ROLE_ACTIVE if robot == r.active else ROLE_HELPER
