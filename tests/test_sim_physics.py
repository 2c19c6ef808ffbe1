"""Physics invariants, drive kinematics, ball contacts and determinism of sim.world/physics."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from engine_c import field
from sim.config import SimConfig
from sim.physics import (
    Geometry,
    _Robots,
    _robots_to_walls,
    _square_depth,
    _stacked_depth,
    _wrap_in_place,
    ball_robot_contact,
    contact_depth,
    drive,
    in_free_space,
    project_to_free_space,
    robot_extents,
    robot_pair_overlaps,
    robots_clear_of_walls,
    wrap_angle,
)
from sim.referee import Situation
from sim.world import World

CFG = SimConfig()
GEOM = Geometry.from_config(CFG)
HL = field.HALF_LENGTH
R = field.BALL_RADIUS


def play_world(batch: int = 1, config: SimConfig = CFG) -> World:
    """A world in normal play (the kick-off positioning phase skipped)."""
    world = World(config, batch=batch)
    world.situation[:] = int(Situation.PLAY)
    return world


def park_robots(world: World) -> None:
    """All robots out of the way along the side walls."""
    for team in range(2):
        for k in range(5):
            world.robots[:, team, k] = (-900.0 + 200.0 * (5 * team + k), 820.0, 0.0)


def chase_commands(world: World, gain: float, bias: np.ndarray) -> np.ndarray:
    """Every robot steers at the ball (plus a per-robot bias), to make crowds and pushes."""
    pose = world.robots
    to_ball = world.ball_pos[:, None, None, :] - pose[..., :2]
    heading = np.arctan2(to_ball[..., 1], to_ball[..., 0]) - pose[..., 2]
    heading = (heading + np.pi) % (2 * np.pi) - np.pi
    forward = 2000.0 * np.cos(heading)
    turn = gain * np.sin(heading)
    return np.stack((forward - turn, forward + turn), axis=-1) + bias


def assert_invariants(world: World, before_wheels: np.ndarray) -> None:
    b = world.batch
    flat = world.robots.reshape(b, 10, 3)
    assert np.all(np.isfinite(world.robots)) and np.all(np.isfinite(world.ball_pos))
    assert robots_clear_of_walls(flat, GEOM).all(), "a robot is inside a wall"
    assert not robot_pair_overlaps(flat).any(), "two robots overlap"
    depth, _, _ = ball_robot_contact(world.ball_pos, flat)
    assert np.all(depth <= 1e-6), f"ball inside a robot by {depth.max()} mm"
    assert in_free_space(world.ball_pos[:, 0], world.ball_pos[:, 1], R, R, GEOM).all()
    assert world.ball_pos.shape == (b, 2)  # exactly one ball per match
    cfg = world.config
    assert np.all(np.abs(world.wheels) <= cfg.wheel_speed_max_mm_s + 1e-9)
    # The referee may stop a robot it moves; otherwise wheels change within the limit.
    change = np.abs(world.wheels - before_wheels)
    limit = cfg.wheel_accel_max_mm_s2 * cfg.dt + 1e-6
    assert np.all((change <= limit) | (world.wheels == 0.0))
    speed = np.hypot(world.ball_vel[:, 0], world.ball_vel[:, 1])
    assert np.all(speed <= cfg.ball_speed_max_mm_s + 1e-6)


finite_or_not = st.one_of(
    st.floats(-6000, 6000), st.sampled_from([np.nan, np.inf, -np.inf, 1e300, -1e300])
)


@settings(max_examples=40)
@given(
    seed=st.integers(0, 2**32 - 1),
    gain=st.floats(0.0, 3000.0),
    weird=st.lists(finite_or_not, min_size=1, max_size=8),
)
def test_invariants_hold_after_every_step(seed: int, gain: float, weird: list[float]) -> None:
    """Random crowds chasing the ball, random biases and junk commands: after every step
    nothing is inside a wall or another body, speeds are within limits, one ball."""
    rng = np.random.default_rng(seed)
    world = play_world(batch=4)
    # Scatter the ball so that corners, walls and goal mouths all get visited.
    world.ball_pos[:] = rng.uniform((-HL + 30, -870), (HL - 30, 870), size=(4, 2))
    world.ball_vel[:] = rng.uniform(-3000, 3000, size=(4, 2))
    bias = rng.uniform(-800, 800, size=(4, 2, 5, 2))
    junk_at = rng.integers(0, 4 * 2 * 5 * 2, size=len(weird))
    for frame in range(45):
        commands = chase_commands(world, gain, bias)
        if frame % 9 == 0:
            commands.reshape(-1)[junk_at] = weird
        before = world.wheels.copy()
        info = world.step(commands)
        expected_bad = np.sum(~np.isfinite(commands), axis=(1, 2, 3))
        assert np.array_equal(info.nonfinite_commands, expected_bad)
        assert_invariants(world, before)


def test_same_seed_and_commands_give_bit_identical_states() -> None:
    rng = np.random.default_rng(3)
    commands = rng.uniform(-2500, 2500, size=(120, 3, 2, 5, 2))
    worlds = [World(batch=3, seed=11), World(batch=3, seed=11)]
    for world in worlds:
        for c in commands:
            world.step(c)
    a, b = worlds
    for name in ("robots", "wheels", "ball_pos", "ball_vel", "score", "time_s", "situation"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_exact_arc_integration_follows_the_circle() -> None:
    """Wheels already at (vl, vr): the robot moves on the circle of radius L/2 (vr+vl)/(vr-vl)."""
    world = play_world()
    park_robots(world)
    world.robots[0, 0, 1] = (0.0, 0.0, 0.0)
    vl, vr = 600.0, 900.0
    world.wheels[0, 0, 1] = (vl, vr)
    commands = np.zeros((1, 2, 5, 2))
    commands[0, 0, 1] = (vl, vr)
    world.ball_pos[0] = (900.0, -700.0)
    frames = 40
    for _ in range(frames):
        world.step(commands)
    base = CFG.wheel_base_mm
    omega = (vr - vl) / base
    radius = 0.5 * base * (vr + vl) / (vr - vl)
    t = frames * CFG.dt
    expected = (radius * np.sin(omega * t), radius * (1 - np.cos(omega * t)))
    np.testing.assert_allclose(world.robots[0, 0, 1, :2], expected, atol=1e-6)
    wrapped = (omega * t + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(world.robots[0, 0, 1, 2], wrapped, atol=1e-9)


def test_wheel_limits_clamp_speed_and_acceleration() -> None:
    world = play_world()
    park_robots(world)
    world.robots[0, 0, 1] = (-500.0, 0.0, 0.0)
    commands = np.zeros((1, 2, 5, 2))
    commands[0, 0, 1] = (1e6, 1e6)
    world.step(commands)
    step = CFG.wheel_accel_max_mm_s2 * CFG.dt
    np.testing.assert_allclose(world.wheels[0, 0, 1], (step, step))
    for _ in range(60):
        world.step(commands)
    np.testing.assert_allclose(world.wheels[0, 0, 1], CFG.wheel_speed_max_mm_s)


def test_nan_commands_count_as_zero() -> None:
    world = play_world()
    world.wheels[0, 1, 2] = (300.0, 300.0)
    commands = np.zeros((1, 2, 5, 2))
    commands[0, 1, 2] = (np.nan, np.inf)
    info = world.step(commands)
    assert info.nonfinite_commands[0] == 2
    step = CFG.wheel_accel_max_mm_s2 * CFG.dt
    np.testing.assert_allclose(world.wheels[0, 1, 2], 300.0 - step)


def test_bad_command_shape_is_refused() -> None:
    world = World(batch=2)
    try:
        world.step(np.zeros((2, 5, 2)))
    except ValueError as err:
        assert "shape" in str(err)
    else:
        raise AssertionError("a wrongly shaped command was accepted")


def test_ball_rolls_with_constant_deceleration() -> None:
    world = play_world()
    park_robots(world)
    world.ball_pos[0] = (-600.0, 0.0)
    world.ball_vel[0] = (1000.0, 0.0)
    frames = 30
    for _ in range(frames):
        world.step(np.zeros((1, 2, 5, 2)))
    t = frames * CFG.dt
    a = CFG.ball_rolling_decel_mm_s2
    np.testing.assert_allclose(world.ball_vel[0], (1000.0 - a * t, 0.0), atol=1e-9)
    np.testing.assert_allclose(world.ball_pos[0], (-600.0 + 1000.0 * t - 0.5 * a * t * t, 0.0))


def test_ball_bounces_off_the_side_wall_with_restitution() -> None:
    cfg = SimConfig(ball_rolling_decel_mm_s2=0.0)
    world = play_world(config=cfg)
    park_robots(world)
    world.robots[0, :, :, 1] = -820.0  # robots along the other wall
    world.ball_pos[0] = (0.0, 800.0)
    world.ball_vel[0] = (0.0, 1000.0)
    for _ in range(20):
        world.step(np.zeros((1, 2, 5, 2)))
    np.testing.assert_allclose(world.ball_vel[0], (0.0, -cfg.wall_restitution * 1000.0))
    assert world.ball_pos[0, 1] <= field.HALF_WIDTH - R


def test_ball_never_enters_a_corner_triangle() -> None:
    cfg = SimConfig(ball_rolling_decel_mm_s2=0.0, wall_restitution=1.0)
    world = play_world(config=cfg)
    park_robots(world)
    world.robots[0, :, :, 1] = -820.0
    world.ball_pos[0] = (900.0, 700.0)
    world.ball_vel[0] = (2000.0, 2000.0)
    limit = HL + field.HALF_WIDTH - field.CORNER_TRIANGLE - np.sqrt(2) * R
    turned = False
    for _ in range(30):
        world.step(np.zeros((1, 2, 5, 2)))
        assert abs(world.ball_pos[0, 0]) + abs(world.ball_pos[0, 1]) <= limit + 1e-6
        turned |= bool(world.ball_vel[0, 0] < 0 and world.ball_vel[0, 1] < 0)
    assert turned, "the 45-degree corner should send the ball straight back"


def test_ball_enters_the_open_goal_and_stops_at_the_back() -> None:
    world = play_world()
    park_robots(world)
    world.ball_pos[0] = (HL - 200.0, 0.0)
    world.ball_vel[0] = (3000.0, 0.0)
    scored = 0
    for _ in range(10):
        scored += world.step(np.zeros((1, 2, 5, 2))).goals[0, 0]
    assert scored == 1  # team 0 attacks +x in the first half


def test_robot_can_drive_into_the_goal_box_but_not_through_its_walls() -> None:
    world = play_world()
    park_robots(world)
    world.ball_pos[0] = (-600.0, -500.0)
    world.robots[0, 0, 0] = (HL - 100.0, 0.0, 0.0)
    commands = np.zeros((1, 2, 5, 2))
    commands[0, 0, 0] = (1500.0, 1500.0)
    for _ in range(40):
        world.step(commands)
    x = world.robots[0, 0, 0, 0]
    assert x > HL  # inside the goal box
    np.testing.assert_allclose(x, HL + field.GOAL_DEPTH - field.ROBOT_HALF, atol=1e-6)


def test_pushed_ball_gets_at_least_the_robot_speed_and_can_be_dribbled() -> None:
    world = play_world()
    park_robots(world)
    world.robots[0, 0, 1] = (-400.0, 0.0, 0.0)
    world.wheels[0, 0, 1] = (1500.0, 1500.0)
    world.ball_pos[0] = (-400.0 + field.ROBOT_HALF + R + 5.0, 0.0)
    commands = np.zeros((1, 2, 5, 2))
    commands[0, 0, 1] = (1500.0, 1500.0)
    touched = False
    for _ in range(6):
        info = world.step(commands)
        touched |= bool(info.ball_touch[0, 0, 1])
    assert touched
    assert world.ball_vel[0, 0] >= 1500.0 - 1e-6
    assert world.ball_pos[0, 0] > world.robots[0, 0, 1, 0] + field.ROBOT_HALF
    assert abs(world.ball_pos[0, 1]) < 1e-6  # a straight push keeps it on the line


def test_deflection_off_a_turned_robot_changes_the_ball_direction() -> None:
    world = play_world()
    park_robots(world)
    world.robots[0, 0, 1] = (0.0, 0.0, np.pi / 4)
    # Off the vertex: the ball meets the face whose outward normal is (-1, 1)/sqrt2.
    world.ball_pos[0] = (-200.0, 30.0)
    world.ball_vel[0] = (2000.0, 0.0)
    for _ in range(12):
        world.step(np.zeros((1, 2, 5, 2)))
    assert world.ball_vel[0, 1] > 500.0 and world.ball_vel[0, 0] < 1000.0


def test_ball_pinned_against_the_wall_stalls_the_robot() -> None:
    world = play_world()
    park_robots(world)
    world.robots[0, 1, :, 1] = -820.0
    world.robots[0, 0, 1] = (300.0, 700.0, np.pi / 2)
    world.ball_pos[0] = (300.0, field.HALF_WIDTH - R - 1.0)
    commands = np.zeros((1, 2, 5, 2))
    commands[0, 0, 1] = (2000.0, 2000.0)
    for _ in range(30):
        before = world.wheels.copy()
        world.step(commands)
        assert_invariants(world, before)
    gap = world.ball_pos[0, 1] - R - (world.robots[0, 0, 1, 1] + field.ROBOT_HALF)
    assert -1e-6 <= gap < 40.0


# --- The fast step: batch independence and the "same bits" claims of sim/physics.py -----


def _run_batch_and_singles(commands: np.ndarray, setup) -> tuple[World, list[World]]:
    batch = commands.shape[1]
    big = World(batch=batch)
    setup(big)
    singles = []
    for m in range(batch):
        w = World(batch=1)
        setup(w)
        for name in ("robots", "wheels", "ball_pos", "ball_vel", "situation"):
            getattr(w, name)[0] = getattr(big, name)[m]
        singles.append(w)
    for c in commands:
        big.step(c)
        for m, w in enumerate(singles):
            w.step(c[m:m + 1])
    return big, singles


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), play=st.booleans())
def test_a_match_does_not_depend_on_the_other_matches_of_its_batch(seed: int,
                                                                  play: bool) -> None:
    """Random crowds (from the kick-off placement with the ball held, or scattered in play)
    in a batch of 4 give bit for bit the states of 4 worlds of one match."""
    rng = np.random.default_rng(seed)
    balls = rng.uniform((-HL + 30, -870), (HL - 30, 870), size=(4, 2))

    def setup(world: World) -> None:
        if play:
            world.situation[:] = int(Situation.PLAY)
            world.ball_pos[:] = balls[: world.batch]

    commands = rng.uniform(-2500, 2500, size=(40, 4, 2, 5, 2))
    big, singles = _run_batch_and_singles(commands, setup)
    for m, w in enumerate(singles):
        for name in ("robots", "wheels", "ball_pos", "ball_vel", "score", "situation"):
            assert getattr(w, name)[0].tobytes() == getattr(big, name)[m].tobytes(), (m, name)


def _reference_drive(poses: np.ndarray, wheels: np.ndarray, commands: np.ndarray,
                     config: SimConfig) -> None:
    """The straightforward drive loop (np.clip, np.sinc, % wrap) the fast one must match."""
    target = np.clip(commands, -config.wheel_speed_max_mm_s, config.wheel_speed_max_mm_s)
    dt = config.sub_dt
    dv = config.wheel_accel_max_mm_s2 * dt
    for _ in range(config.substeps):
        wheels += np.clip(target - wheels, -dv, dv)
        v = 0.5 * (wheels[..., 0] + wheels[..., 1])
        dtheta = (wheels[..., 1] - wheels[..., 0]) * (dt / config.wheel_base_mm)
        half = 0.5 * dtheta
        chord = v * dt * np.sinc(half / np.pi)
        heading = poses[..., 2] + half
        poses[..., 0] += chord * np.cos(heading)
        poses[..., 1] += chord * np.sin(heading)
        poses[..., 2] += dtheta
    poses[..., 2] = (poses[..., 2] + np.pi) % (2.0 * np.pi) - np.pi


@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1), spin=st.booleans())
def test_fast_drive_matches_the_reference_loop_bit_for_bit(seed: int, spin: bool) -> None:
    rng = np.random.default_rng(seed)
    poses = np.stack((rng.uniform(-900, 900, (7, 10)), rng.uniform(-700, 700, (7, 10)),
                      rng.uniform(-20, 20, (7, 10))), axis=-1)
    wheels = rng.uniform(-2000, 2000, (7, 10, 2))
    commands = rng.uniform(-4000, 4000, (7, 10, 2))
    if spin:  # straight lines (dtheta = 0 exactly) and pure turns
        commands[:, :5, 1] = commands[:, :5, 0]
        wheels[:, :5, 1] = wheels[:, :5, 0]
        commands[:, 5:, 1] = -commands[:, 5:, 0]
    expected_poses, expected_wheels = poses.copy(), wheels.copy()
    _reference_drive(expected_poses, expected_wheels, commands, CFG)
    drive(poses, wheels, commands, CFG)
    assert poses.tobytes() == expected_poses.tobytes()
    assert wheels.tobytes() == expected_wheels.tobytes()


@settings(max_examples=50)
@given(angles=st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=20))
def test_in_place_wrap_matches_wrap_angle(angles: list[float]) -> None:
    values = np.array(angles + [np.pi, -np.pi, np.nextafter(np.pi, 0.0), 0.0, -0.0, 3 * np.pi])
    expected = wrap_angle(values)
    _wrap_in_place(values)
    assert values.tobytes() == expected.tobytes()


@settings(max_examples=50)
@given(seed=st.integers(0, 2**32 - 1), spread=st.floats(1.0, 200.0))
def test_depth_shortcuts_give_the_bits_of_the_reference_contact(seed: int,
                                                                 spread: float) -> None:
    """The stacked depth (the step's) equals contact_depth, and the depth-only square test
    (unblocking) equals ball_robot_contact's depth, inside, outside and at the faces."""
    rng = np.random.default_rng(seed)
    poses = np.stack((rng.uniform(-900, 900, (6, 10)), rng.uniform(-700, 700, (6, 10)),
                      rng.uniform(-np.pi, np.pi, (6, 10))), axis=-1)
    poses[:, 0, 2] = 0.0  # axis-aligned squares hit the faces exactly
    ball = poses[:, rng.integers(0, 10), :2] + rng.normal(0.0, spread, (6, 2))
    ball[0] = poses[0, 0, :2] + (field.ROBOT_HALF + R, 0.0)  # touching a face
    ball[1] = poses[1, 3, :2]  # at a centre
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    reference = contact_depth(ball[:, 0:1], ball[:, 1:2], poses[..., 0], poses[..., 1], c, s)
    stacked = _stacked_depth(ball.T, poses[..., :2].transpose(2, 1, 0), c.T, s.T).T
    assert stacked.tobytes() == np.ascontiguousarray(reference).tobytes()
    exact, _, _ = ball_robot_contact(ball, poses)
    assert _square_depth(ball, poses).tobytes() == exact.tobytes()


@settings(max_examples=50)
@given(seed=st.integers(0, 2**32 - 1))
def test_screened_wall_projection_matches_projecting_every_robot(seed: int) -> None:
    """Robots near and in walls, corners and goal boxes: the cheap screen skips only robots
    the projection would leave exactly where they are."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-HL - 160, HL + 160, (10, 8))
    y = rng.uniform(-field.HALF_WIDTH - 20, field.HALF_WIDTH + 20, (10, 8))
    theta = rng.uniform(-np.pi, np.pi, (10, 8))
    poses = np.stack((x.T, y.T, theta.T), axis=-1)  # (B, N, 3)
    bots = _Robots(poses, np.zeros((8, 10, 2)))
    bots.headings()
    _robots_to_walls(bots, GEOM, None)
    extent, support = robot_extents(theta)
    px, py, _ = project_to_free_space(x, y, extent, support, GEOM)
    assert bots.x.tobytes() == px.tobytes() and bots.y.tobytes() == py.tobytes()


def test_a_tiny_overlap_is_not_pushed_because_another_match_has_a_big_one() -> None:
    """The separation passes run per match: an overlap below the 1e-6 mm tolerance stays
    as it is whether or not another match of the batch needs separating (an earlier version
    pushed it only in the batch)."""
    from sim.physics import ROBOT_PAIR_DISTANCE

    world = play_world(batch=2)
    park_robots(world)
    world.ball_pos[:] = (0.0, -600.0)
    world.robots[:, 0, 1] = (-300.0, 0.0, 0.0)
    world.robots[0, 0, 2] = (-300.0 + ROBOT_PAIR_DISTANCE - 5e-7, 0.0, 0.0)  # tiny overlap
    world.robots[1, 0, 2] = (-300.0 + ROBOT_PAIR_DISTANCE - 10.0, 0.0, 0.0)  # a real one
    single = play_world(batch=1)
    single.robots[0] = world.robots[0]
    single.ball_pos[0] = world.ball_pos[0]
    zero = np.zeros((2, 2, 5, 2))
    world.step(zero)
    single.step(zero[:1])
    assert world.robots[0].tobytes() == single.robots[0].tobytes()
    assert world.robots[0, 0, 2, 0] == -300.0 + ROBOT_PAIR_DISTANCE - 5e-7  # not moved
    assert not robot_pair_overlaps(world.robots[1:].reshape(1, 10, 3)).any()  # separated


@settings(max_examples=50)
@given(seed=st.integers(0, 2**32 - 1), same=st.booleans())
def test_pair_offsets_by_incidence_product_are_exact_differences(seed: int, same: bool) -> None:
    from sim.physics import _pair_offsets, _pair_tables

    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1200, 1200, (2, 10, 9)) * rng.choice([1e-9, 1.0, 1e3], (2, 10, 9))
    if same:
        xy[:, 3] = xy[:, 4]  # coincident robots
    first, second, _ = _pair_tables(10)
    expected = xy[:, second] - xy[:, first]
    assert _pair_offsets(xy).tobytes() == expected.tobytes()
