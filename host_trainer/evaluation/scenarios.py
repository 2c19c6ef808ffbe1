"""Seeded skill scenarios in the simulator, judged by the trainer's own success criteria.

Each scenario places the world in play, gives one field player (robot 1, the *agent*)
one skill action for the whole episode, and drives our five robots through the C
engine's batch skill entry point as a training rollout does (`host_trainer.training.rollout`:
noisy vision with latency, the acceleration limit relative to the previous command) but
with the vision frame's ball and the true ball velocity - the skills' aims were measured
so; training rollouts since session 5 see the ball as the on-site step estimates it
(`engine_c.BallFilters`) - with the engine's stuck detector
(the batch entry point's `stuck` state, as the single-step engine in matches). Our
keeper is the engine's; our other field players get action 0 (stand still). Every
`DECISION_FRAMES` frames the interval closes and
`host_trainer.method.success.EpisodeState.judge` says whether the episode has succeeded --
the same definitions the trainer uses for the paper's success rates (Eq 31), so a
number here means what it means in training.

Scenarios (positions in our frame, own goal at -x; all drawn from one seed):

- ``shoot_empty``: ball at random in the attacking third (x 400..900, |y| <= 550),
  agent 250..600 mm from it at a random bearing and heading, no opponent on the field
  (all five parked along the far wall); success = shoot criterion (agent touched the
  ball, then a goal or a ball rolling at >= 300 mm/s into the goal mouth).
- ``shoot_keeper``: the same with the tier4 opponent's goalkeeper defending.
- ``intercept``: ball rolling at 300..1500 mm/s in a random direction from a random
  point of the inner field, agent 300..900 mm away; success = intercept criterion (we
  did not hold the ball at the start; the agent touched it and our team holds it).
- ``clear``: ball near our goal (x -1000..-650, |y| <= 500; moved up the field out of
  our goal area grown by a robot's reach, which is the keeper's), a tier2 attacker 250..400
  mm from the ball on its far side (the only active opponent), the agent a defender
  150..350 mm from the ball on its goal side (within 60 degrees of the ball-to-goal
  line, random heading);
  success = clear criterion (issue 4's definition: ball in our half at the start, agent
  touched it, never across our goal mouth, no goal against; the ball in the opponent half
  now, or on a wing beside our penalty area >= 200 mm further up the field).
- ``clear_half``: the same worlds judged by the old, stricter clear rule (ball in the
  opponent half now), kept for comparison.
- ``pass``: ball 150..300 mm in front of the agent, a teammate (robot 2) standing free
  500..1000 mm away; success = pass criterion (the next touch after the agent's is by
  another of our field players, no opponent touch between).
- ``dribble``: ball in midfield, agent behind it, one still opponent ahead; success =
  dribble criterion (the agent touches the ball in the interval, we hold it, and it is
  >= 100 mm nearer the opponent goal than at the start).
- ``mark``: four still opponents in our half, the agent anywhere in our half; success
  = mark criterion (within 150 mm of the segment from the opponent nearest our goal to
  the goal centre, on the goal side, outside our penalty area: at its edge on the line
  goal -> opponent when the opponent stands inside it).

Parked robots stand along the side walls, out of the way. An episode that has not
succeeded within `timeout_s` fails.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from engine_c import field
from host_trainer.method.success import (
    CLEAR,
    DRIBBLE,
    INTERCEPT,
    MARK,
    MARK_AREA_REACH,
    PASS,
    SHOOT,
    EpisodeState,
)

DECISION_FRAMES = 6  # the trainer's default decision period K (host_trainer.method.config)
AGENT = 1  # robot index of the agent
# Parking spots along the side walls (x, y, theta), far from the play.
OURS_PARKED = np.array([[-1040.0, 0.0, np.pi / 2], [-800.0, -850.0, 0.0],
                        [-500.0, -850.0, 0.0], [-200.0, -850.0, 0.0], [100.0, -850.0, 0.0]])
THEIRS_PARKED = np.array([[1040.0, 0.0, np.pi / 2], [-800.0, 850.0, 0.0],
                          [-500.0, 850.0, 0.0], [-200.0, 850.0, 0.0], [100.0, 850.0, 0.0]])


@dataclass
class Setup:
    """Initial world of B scenario runs in our frame (= absolute: first half, team 0)."""

    ours: np.ndarray  # (B, 5, 3) x, y, theta
    theirs: np.ndarray  # (B, 5, 3)
    ball: np.ndarray  # (B, 2)
    ball_vel: np.ndarray  # (B, 2)
    active_opponents: np.ndarray  # (5,) bool: opponent robots driven by the opponent team


@dataclass(frozen=True)
class Scenario:
    name: str
    action: int
    opponent: str  # sim.opponents team driving the active opponents ("still": nobody)
    timeout_s: float
    build: Callable[[np.random.Generator, int], Setup]
    criterion: str
    clear_rule: str = "away"  # host_trainer.method.success.CLEAR_RULES
    worlds_of: str = ""  # draw the worlds of this scenario name instead of our own


def _parked(b: int) -> tuple[np.ndarray, np.ndarray]:
    return (np.repeat(OURS_PARKED[None], b, axis=0).copy(),
            np.repeat(THEIRS_PARKED[None], b, axis=0).copy())


def _around(rng: np.random.Generator, centre: np.ndarray, r_lo: float, r_hi: float
            ) -> np.ndarray:
    """(B, 3) poses at a random distance and bearing from centre (B, 2), random heading,
    kept inside the field."""
    b = centre.shape[0]
    r = rng.uniform(r_lo, r_hi, b)
    a = rng.uniform(-np.pi, np.pi, b)
    xy = centre + np.stack((r * np.cos(a), r * np.sin(a)), axis=1)
    xy[:, 0] = np.clip(xy[:, 0], -field.HALF_LENGTH + 120, field.HALF_LENGTH - 120)
    xy[:, 1] = np.clip(xy[:, 1], -field.HALF_WIDTH + 120, field.HALF_WIDTH - 120)
    return np.column_stack((xy, rng.uniform(-np.pi, np.pi, b)))


def _shoot(rng: np.random.Generator, b: int, keeper: bool) -> Setup:
    ours, theirs = _parked(b)
    ball = np.column_stack((rng.uniform(400, 900, b), rng.uniform(-550, 550, b)))
    ours[:, AGENT] = _around(rng, ball, 250, 600)
    active = np.zeros(5, dtype=bool)
    if keeper:
        theirs[:, 0] = [field.HALF_LENGTH - 60.0, 0.0, np.pi / 2]
        active[0] = True
    return Setup(ours, theirs, ball, np.zeros((b, 2)), active)


def _intercept(rng: np.random.Generator, b: int) -> Setup:
    ours, theirs = _parked(b)
    ball = np.column_stack((rng.uniform(-600, 600, b), rng.uniform(-450, 450, b)))
    speed, heading = rng.uniform(300, 1500, b), rng.uniform(-np.pi, np.pi, b)
    ours[:, AGENT] = _around(rng, ball, 300, 900)
    return Setup(ours, theirs, ball, np.column_stack((speed * np.cos(heading),
                                                      speed * np.sin(heading))),
                 np.zeros(5, dtype=bool))


def _clear(rng: np.random.Generator, b: int) -> Setup:
    ours, theirs = _parked(b)
    ball = np.column_stack((rng.uniform(-1000, -650, b), rng.uniform(-500, 500, b)))
    # not inside our goal area grown by a robot's reach: a ball there is the keeper's (a
    # field player may not go in to clear it), so the agent could never be judged fairly
    in_front = np.abs(ball[:, 1]) < field.GOAL_AREA_WIDTH / 2.0 + MARK_AREA_REACH
    ball[in_front, 0] = np.maximum(
        ball[in_front, 0], -field.HALF_LENGTH + field.GOAL_AREA_DEPTH + MARK_AREA_REACH)
    # the attacker stands on the ball's far side from our goal, facing the goal
    away = ball - np.array([-field.HALF_LENGTH, 0.0])
    away /= np.linalg.norm(away, axis=1, keepdims=True)
    d = rng.uniform(250, 400, b)[:, None]
    att = ball + d * away
    theirs[:, 1] = np.column_stack((att, np.arctan2(-away[:, 1], -away[:, 0])))
    # the defender: goal side of the ball, 150..350 mm from it, within +-60 deg of the
    # ball-to-goal direction, random heading
    ang = np.arctan2(-away[:, 1], -away[:, 0]) + rng.uniform(-np.pi / 3, np.pi / 3, b)
    r = rng.uniform(150, 350, b)
    me = ball + r[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
    me[:, 0] = np.maximum(me[:, 0], -field.HALF_LENGTH + field.GOAL_AREA_DEPTH + 60)
    ours[:, AGENT] = np.column_stack((me, rng.uniform(-np.pi, np.pi, b)))
    active = np.zeros(5, dtype=bool)
    active[1] = True
    return Setup(ours, theirs, ball, np.zeros((b, 2)), active)


def _pass(rng: np.random.Generator, b: int) -> Setup:
    ours, theirs = _parked(b)
    me = np.column_stack((rng.uniform(-700, 300, b), rng.uniform(-500, 500, b),
                          rng.uniform(-np.pi, np.pi, b)))
    d = rng.uniform(150, 300, b)
    ball = me[:, :2] + d[:, None] * np.column_stack((np.cos(me[:, 2]), np.sin(me[:, 2])))
    ball = np.clip(ball, [-900, -650], [900, 650])
    mate = _around(rng, ball, 500, 1000)
    ours[:, AGENT], ours[:, 2] = me, mate
    return Setup(ours, theirs, ball, np.zeros((b, 2)), np.zeros(5, dtype=bool))


def _dribble(rng: np.random.Generator, b: int) -> Setup:
    ours, theirs = _parked(b)
    ball = np.column_stack((rng.uniform(-500, 300, b), rng.uniform(-400, 400, b)))
    ours[:, AGENT] = np.column_stack((ball[:, 0] - rng.uniform(120, 300, b),
                                      ball[:, 1] + rng.uniform(-100, 100, b),
                                      rng.uniform(-np.pi, np.pi, b)))
    theirs[:, 1] = np.column_stack((ball[:, 0] + rng.uniform(250, 500, b),
                                    ball[:, 1] + rng.uniform(-150, 150, b), np.full(b, np.pi)))
    return Setup(ours, theirs, ball, np.zeros((b, 2)), np.zeros(5, dtype=bool))


def _mark(rng: np.random.Generator, b: int) -> Setup:
    ours, theirs = _parked(b)
    for k in range(1, 5):
        theirs[:, k] = np.column_stack((rng.uniform(-800, 0, b), rng.uniform(-600, 600, b),
                                        rng.uniform(-np.pi, np.pi, b)))
    ours[:, AGENT] = np.column_stack((rng.uniform(-900, 500, b), rng.uniform(-700, 700, b),
                                      rng.uniform(-np.pi, np.pi, b)))
    ball = np.column_stack((rng.uniform(200, 800, b), rng.uniform(-600, 600, b)))
    return Setup(ours, theirs, ball, np.zeros((b, 2)), np.zeros(5, dtype=bool))


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("shoot_empty", SHOOT, "still", 6.0, lambda r, b: _shoot(r, b, False),
             "touched, then a goal or the ball rolling >= 300 mm/s into the goal mouth"),
    Scenario("shoot_keeper", SHOOT, "tier4", 6.0, lambda r, b: _shoot(r, b, True),
             "as shoot_empty, past tier4's goalkeeper"),
    Scenario("intercept", INTERCEPT, "still", 6.0, _intercept,
             "we did not hold the ball at the start; the agent touched it, we hold it"),
    Scenario("clear", CLEAR, "tier2", 6.0, _clear,
             "ball in our half at the start, the agent touched it, never across our goal "
             "mouth, no goal against; ball in their half, or beside our penalty area and "
             ">= 200 mm further up the field"),
    Scenario("clear_half", CLEAR, "tier2", 6.0, _clear,
             "(old, stricter rule) ball in our half at the start, the agent touched it, "
             "ball in their half now", clear_rule="half", worlds_of="clear"),
    Scenario("pass", PASS, "still", 6.0, _pass,
             "the next touch after the agent's is by another of our field players"),
    Scenario("dribble", DRIBBLE, "still", 6.0, _dribble,
             "agent touches the ball, we hold it, ball >= 100 mm further up the field"),
    Scenario("mark", MARK, "still", 4.0, _mark,
             "within 150 mm of the segment from the opponent nearest our goal to the goal, "
             "goal side, outside our penalty area (at its edge on the line when the opponent "
             "is inside)"),
)}


@dataclass
class ScenarioResult:
    name: str
    runs: int
    successes: int
    median_time_s: float | None  # of the successful runs
    criterion: str

    @property
    def rate(self) -> float:
        return self.successes / self.runs if self.runs else 0.0

    def to_dict(self) -> dict[str, object]:
        return {"runs": self.runs, "successes": self.successes,
                "success_rate": round(self.rate, 4),
                "median_time_s": None if self.median_time_s is None
                else round(self.median_time_s, 3),
                "criterion": self.criterion}


def run_scenario(scenario: Scenario, runs: int, seed: int,
                 tables: bytes | None = None) -> ScenarioResult:
    """Play `runs` seeded episodes of one scenario, batched; see the module docstring."""
    import engine_c
    from host_trainer.method.rewards import IntervalTracker
    from sim.config import SimConfig, VisionConfig
    from sim.drive import DriveLimits
    from sim.opponents import make_team
    from sim.referee import Situation
    from sim.vision import VisionModel
    from sim.world import World

    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    rng = np.random.default_rng([seed, sum(map(ord, scenario.worlds_of or scenario.name))])
    setup = scenario.build(rng, runs)
    cfg = SimConfig()
    world = World(cfg, runs, seed)
    world.situation[:] = int(Situation.PLAY)
    world.robots[:, 0] = setup.ours
    world.robots[:, 1] = setup.theirs
    world.ball_pos[:] = setup.ball
    world.ball_vel[:] = setup.ball_vel
    world.wheels[:] = 0.0
    world.referee.restart_clocks(world.ball_pos, np.ones(runs, dtype=bool))
    eyes = VisionModel(VisionConfig(), runs, seed + 1)
    opp = make_team(scenario.opponent, limits=DriveLimits.from_config(cfg), fps=cfg.fps)
    opp.reset(runs, seed + 2)
    engine = engine_c.Engine(tables)
    tracker = IntervalTracker(runs)
    episodes = EpisodeState(runs, clear_rule=scenario.clear_rule)
    actions = np.zeros((runs, 5), dtype=np.int64)
    actions[:, AGENT] = scenario.action
    agent_actions = actions[:, 1:5]
    episodes.begin(agent_actions, agent_actions > 0, world.ball_pos[:, 0], tracker.owner)
    prev = np.zeros((runs, 5, 2), dtype=np.int64)
    stuck = np.zeros((runs, 5, 5), dtype=np.int32)  # the engine's stuck detector state
    done_at = np.full(runs, -1.0)
    frames = int(round(scenario.timeout_s * cfg.fps))
    for f in range(1, frames + 1):
        mine, theirs_view = eyes.observe(world)
        wheels = engine.batch_skill_commands(mine.ball, world.ball_vel, mine.ours, mine.theirs,
                                             actions, mine.game_state, prev, stuck=stuck)
        prev = wheels.astype(np.int64)
        theirs_cmd = opp.act(theirs_view) * setup.active_opponents[None, :, None]
        info = world.step(np.stack((wheels.astype(float), theirs_cmd), axis=1))
        tracker.update(info.goals, info.ball_touch, info.situation_started, world.ball_pos,
                       ~world.finished)
        if f % DECISION_FRAMES == 0:
            ev = tracker.take_evidence(world.ball_pos, world.ball_vel, world.robots[:, 0, :, :2],
                                       world.robots[:, 1, :, :2])
            ok = episodes.judge(ev)[:, AGENT - 1]
            done_at = np.where(ok & (done_at < 0), f / cfg.fps, done_at)
            if (done_at >= 0).all():
                break
    won = done_at >= 0
    median = float(np.median(done_at[won])) if won.any() else None
    return ScenarioResult(scenario.name, runs, int(won.sum()), median, scenario.criterion)


def run_suite(runs: int = 100, seed: int = 0, names: list[str] | None = None,
              tables: bytes | None = None) -> dict[str, ScenarioResult]:
    """Every scenario (or those named), `runs` episodes each."""
    chosen = names or list(SCENARIOS)
    unknown = [n for n in chosen if n not in SCENARIOS]
    if unknown:
        raise ValueError(f"unknown scenarios {unknown}; known: {', '.join(SCENARIOS)}")
    return {n: run_scenario(SCENARIOS[n], runs, seed, tables) for n in chosen}


AIMS = {"shoot_empty": 0.90, "shoot_keeper": 0.50, "intercept": 0.85, "clear": 0.90,
        "pass": 0.70}  # issue 4's aims


def suite_report(runs: int = 100, seed: int = 0, names: list[str] | None = None,
                 tables: bytes | None = None) -> dict[str, object]:
    """The suite as a JSON-ready dict: command settings and one entry per scenario."""
    results = run_suite(runs, seed, names, tables)
    return {"runs": runs, "seed": seed, "decision_frames": DECISION_FRAMES,
            "command": f"mirosot bench skills --json --runs {runs} --seed {seed}",
            "scenarios": {n: r.to_dict() | {"aim": AIMS.get(n)} for n, r in results.items()}}


def suite_markdown(report: dict[str, object]) -> str:
    rows = ["| scenario | success rate | aim | median time to success (s) | criterion |",
            "|---|---|---|---|---|"]
    scen = report["scenarios"]
    assert isinstance(scen, dict)
    for name, r in scen.items():
        aim = "" if r["aim"] is None else f">= {r['aim']:.0%}"
        med = "-" if r["median_time_s"] is None else f"{r['median_time_s']:.2f}"
        rows.append(f"| {name} | {r['success_rate']:.0%} ({r['successes']}/{r['runs']}) | "
                    f"{aim} | {med} | {r['criterion']} |")
    return (f"# Skill scenarios\n\n`{report['command']}`\n\n" + "\n".join(rows) + "\n")
