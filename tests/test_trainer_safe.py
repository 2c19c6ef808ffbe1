"""Probes, their return statistics and the safe export (host_trainer/training/action_stats.py):
the traces against returns computed directly, the delta-method error against the plain
sample error, the gate on planted effects and on pure noise, the balanced and guarded
gates (an effect that reverses between opponents, a guard that shows harm or cannot
test), probes in a short run (after the warm start only, resumable), `mirosot export
--safe` and its refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from trainer_helpers import (
    TrainedRuns,
    assert_parallel_refused,
    assert_same_checkpoint,
    train_in_pieces,
)

from host_trainer.method.config import TrainConfig
from host_trainer.training.action_stats import (
    BASELINE,
    COLUMNS,
    N_RULES,
    ActionStats,
    Comparison,
    ReturnTraces,
    credit_columns,
    safe_consequents,
    screen,
)
from host_trainer.training.checkpoint import load_checkpoint
from host_trainer.training.train import CHECKPOINT

TINY = dict(seed=5, matches=2, trials=4, trial_seconds=6.0, decision_frames=3,
            n_joint_teammates=1, selection="qmax", initial_policy="expert",
            initial_q=-1000.0, initial_expert_q=0.0, warm_start_trials=2,
            warm_start_margin=1.5, explore_hold=4, probe_rate=0.2, eval_period=2,
            checkpoint_period=1, sharing_period=2, pnn_relabel_period=2, workers=1)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.5, 1.0))
def test_traces_sum_the_discounted_returns(seed: int, gamma: float) -> None:
    """S(j, c) = sum_m alpha_bar_j(m) G_m and W = sum_m alpha_bar_j(m) over the credited
    decisions m, G_m = sum_{k >= m} gamma^(k - m) r_k (r_k the reward reported on tick
    k + 1, as the rollout reports the interval's reward before the tick's decisions)."""
    rng = np.random.default_rng(seed)
    ticks = 12
    alpha = np.zeros((ticks, 1, 4, N_RULES))
    for t in range(ticks):
        for i in range(4):
            rules = rng.choice(N_RULES, size=3, replace=False)
            alpha[t, 0, i, rules] = rng.dirichlet(np.ones(3))
    column = rng.integers(-1, COLUMNS, size=(ticks, 1, 4))
    rewards = rng.normal(size=(ticks + 1, 1))
    tr = ReturnTraces(1, gamma)
    for t in range(ticks + 1):
        tr.reward(rewards[t])
        if t == ticks:
            break
        tr.advance()
        tr.decide(alpha[t], column[t])
    want_s = np.zeros((4, N_RULES, COLUMNS))
    want_w = np.zeros((4, N_RULES, COLUMNS))
    for m in range(ticks):
        g = sum(gamma ** (k - m) * rewards[k + 1, 0] for k in range(m, ticks))
        for i in range(4):
            c = column[m, 0, i]
            if c >= 0:
                want_s[i, :, c] += alpha[m, 0, i] * g
                want_w[i, :, c] += alpha[m, 0, i]
    assert np.allclose(tr.s[0], want_s)
    assert np.allclose(tr.w[0], want_w)


def test_credit_columns() -> None:
    decided = np.array([[True, True, True, False]])
    was_held = np.array([[False, True, False, False]])
    probed = np.array([[False, False, True, False]])
    actions = np.array([[2, 3, 5, 1]])
    assert credit_columns(decided, was_held, probed, actions).tolist() == [[BASELINE, -1, 4, -1]]


def _stats_from_units(s_units: np.ndarray, w_units: np.ndarray) -> ActionStats:
    """ActionStats of per-unit sums (n, 729, 7)."""
    stats = ActionStats.empty()

    class Fake:
        s = s_units
        w = w_units

    stats.add_trial(Fake())  # type: ignore[arg-type]
    return stats


def test_delta_method_is_the_sample_error_for_unit_weights() -> None:
    """With W_u = 1 in every unit, mu is the sample mean and Var(mu) the sample variance / n."""
    rng = np.random.default_rng(1)
    n = 50
    s = rng.normal(3.0, 2.0, size=(n, N_RULES, COLUMNS))
    mu, var = _stats_from_units(s, np.ones_like(s)).means()
    assert np.allclose(mu, s.mean(axis=0))
    assert np.allclose(var, s.var(axis=0, ddof=1) / n)


def test_means_undefined_with_fewer_than_two_units() -> None:
    s = np.zeros((1, N_RULES, COLUMNS))
    mu, var = _stats_from_units(s, np.ones_like(s)).means()
    assert np.isnan(mu).all() and np.isnan(var).all()


def _planted(effect: float, seed: int, units: int = 80) -> ActionStats:
    """Units where every probe and the baseline return N(0, 1) per unit weight, except
    that action 3 (pass) in rule 100 returns `effect` more."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.2, 1.0, size=(units, N_RULES, COLUMNS))
    g = rng.normal(size=w.shape)
    g[:, 100, 2] += effect
    return _stats_from_units(g * w, w)


def _gate_case(effect: float, seed: int, units: int = 80) -> tuple[np.ndarray, np.ndarray]:
    """The gate on _planted statistics, the expert shooting everywhere: (expert,
    consequents)."""
    expert = np.ones(N_RULES, dtype=np.int64)  # shoot everywhere
    result = safe_consequents(_planted(effect, seed, units), expert, 0.95, 20)
    assert result.tested == (N_RULES * 5 if units >= 20 else 0)
    return expert, result.consequents


def test_gate_finds_a_planted_advantage() -> None:
    expert, cons = _gate_case(effect=2.0, seed=2)
    assert cons[100] == 3
    assert np.array_equal(np.delete(cons, 100), np.delete(expert, 100))


@pytest.mark.parametrize("seed", range(5))
def test_gate_keeps_the_expert_under_pure_noise(seed: int) -> None:
    """3,645 comparisons of equal actions: the Bonferroni bound changes no rule."""
    expert, cons = _gate_case(effect=0.0, seed=seed)
    assert np.array_equal(cons, expert)


def test_gate_ignores_a_worse_or_unsupported_action() -> None:
    expert, cons = _gate_case(effect=-3.0, seed=3)
    assert np.array_equal(cons, expert)
    _, cons = _gate_case(effect=5.0, seed=3, units=10)  # below min_units: not tested
    assert np.array_equal(cons, expert)


def test_balanced_comparison_by_hand() -> None:
    """Two groups: the mean of their advantages, sqrt(se1^2 + se2^2) / 2, tested only
    where both tested."""
    shape = (N_RULES, 6)
    a = Comparison(np.full(shape, 3.0), np.full(shape, 0.6), np.ones(shape, dtype=bool))
    tested = np.ones(shape, dtype=bool)
    tested[7, 2] = False
    b = Comparison(np.where(tested, -1.0, np.nan), np.where(tested, 0.8, np.nan), tested)
    both = Comparison.balanced([a, b])
    assert np.allclose(both.advantage[0], 1.0) and np.allclose(both.stderr[0], 0.5)
    assert not both.tested[7, 2] and np.isnan(both.advantage[7, 2])
    assert np.allclose(Comparison.balanced([a]).advantage, a.advantage)
    with pytest.raises(ValueError, match="at least one group"):
        Comparison.balanced([])


def test_balanced_gate_rejects_an_effect_that_reverses_between_opponents() -> None:
    """Pass is much better in rule 100 against one opponent and as much worse against
    another: pooled with the first alone it passes, balanced over both it does not."""
    expert = np.ones(N_RULES, dtype=np.int64)
    good, bad = _planted(2.0, seed=2), _planted(-2.0, seed=7)
    assert safe_consequents(good, expert).consequents[100] == 3
    groups = [Comparison.of(good, 20), Comparison.of(bad, 20)]
    result = safe_consequents(Comparison.balanced(groups), expert)
    assert np.array_equal(result.consequents, expert)
    # the same effect against both opponents passes the balanced gate
    twice = [Comparison.of(good, 20), Comparison.of(_planted(2.0, seed=8), 20)]
    assert safe_consequents(Comparison.balanced(twice), expert).consequents[100] == 3


def test_guard_blocks_a_change_it_shows_harmful_or_cannot_test() -> None:
    expert = np.ones(N_RULES, dtype=np.int64)
    good = _planted(2.0, seed=2)
    for guard, blocked in ((_planted(-2.0, seed=7), True),     # harmful there
                           (_planted(2.0, seed=9, units=10), True),  # too few units
                           (_planted(0.5, seed=9), False)):    # harmless there
        result = safe_consequents(good, expert, guards=[Comparison.of(guard, 20)])
        assert bool(result.consequents[100] == 1) == blocked
        assert ((100, 3) in result.guarded) == blocked


def test_screen_then_confirm() -> None:
    """Screening picks per rule the best non-expert action, the largest t first; the
    confirmation runs test only those, with z corrected over them: a true effect too
    small for the 3,645-pair Bonferroni bound passes, a screening fluke does not."""
    expert = np.ones(N_RULES, dtype=np.int64)
    small = _planted(0.3, seed=4, units=300)  # t 3.6: below z = 4.2 over 3,645 pairs
    assert safe_consequents(small, expert).consequents[100] == 1
    screened = screen(Comparison.of(small, 20), expert, 10)
    assert len(screened) == 10 and (100, 3) in [(j, a) for j, a, _ in screened]
    assert [t for _, _, t in screened] == sorted((t for _, _, t in screened), reverse=True)
    assert all(a != 1 for _, a, _ in screened) and len({j for j, _, _ in screened}) == 10
    confirmed = safe_consequents(small, expert, confirm=Comparison.of(
        _planted(0.3, seed=11, units=300), 20))
    assert confirmed.consequents[100] == 3 and confirmed.tested == 10
    assert np.count_nonzero(confirmed.consequents != expert) == 1
    assert abs(confirmed.z - 2.576) < 0.01
    fluke = safe_consequents(small, expert, confirm=Comparison.of(
        _planted(0.0, seed=11, units=300), 20))
    assert np.array_equal(fluke.consequents, expert)
    with pytest.raises(ValueError, match="candidates"):
        safe_consequents(small, expert, candidates=0)


def test_fixed_thresholds() -> None:
    """--t-min replaces the Bonferroni z (a t 3.6 effect passes at 3, not at the
    default), --guard-t the guards' z1 (a guard with t about -1 blocks at 0, not at 2)."""
    expert = np.ones(N_RULES, dtype=np.int64)
    small = _planted(0.3, seed=4, units=300)
    assert safe_consequents(small, expert).consequents[100] == 1
    loose = safe_consequents(small, expert, t_min=3.0)
    assert loose.consequents[100] == 3 and loose.z == 3.0
    guard = Comparison.of(_planted(-0.1, seed=6, units=300), 20)
    assert -2.0 < guard.t()[100, 2] < 0.0
    assert safe_consequents(small, expert, guards=[guard], t_min=3.0,
                            guard_t=0.0).consequents[100] == 1
    assert safe_consequents(small, expert, guards=[guard], t_min=3.0,
                            guard_t=2.0).consequents[100] == 3
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="t_min"):
            safe_consequents(small, expert, t_min=bad)
        with pytest.raises(ValueError, match="guard_t"):
            safe_consequents(small, expert, guard_t=bad)


def test_gate_refusals() -> None:
    stats = ActionStats.empty()
    expert = np.ones(N_RULES, dtype=np.int64)
    with pytest.raises(ValueError, match="confidence"):
        safe_consequents(stats, expert, confidence=1.0)
    with pytest.raises(ValueError, match="min_units"):
        safe_consequents(stats, expert, min_units=1)
    with pytest.raises(ValueError, match="expert consequents"):
        safe_consequents(stats, np.zeros(N_RULES, dtype=np.int64))
    with pytest.raises(ValueError, match="action statistics"):
        ActionStats.from_arrays({f"action_stats_{k}": np.zeros((3, 3)) for k in
                                 ("units", "s", "w", "ss", "ww", "sw")})
    assert ActionStats.from_arrays({}) is None


# --- short runs: TINY trained once (trained_runs), shared by the tests below -------------

@pytest.fixture(scope="module")
def pieces(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, np.ndarray]]]:
    """TINY stopped when its warm start ends (trial 2) and again after trial 3, resumed each
    time: the run directory and the checkpoint arrays at the two stops."""
    out = tmp_path_factory.mktemp("pieces")
    return out, train_in_pieces(TrainConfig(**TINY), out, (2, 3))


@pytest.mark.slow
def test_probes_after_the_warm_start_only(trained_runs: TrainedRuns, pieces: tuple[
        Path, list[dict[str, np.ndarray]]]) -> None:
    """No statistics in the warm start (the checkpoint when its 2 trials end); after it
    probes of every action are credited, and the baseline far more often."""
    after_warm = pieces[1][0]
    assert after_warm["action_stats_w"].sum() == 0.0
    run = trained_runs.get(TrainConfig(**TINY))
    stats = ActionStats.from_arrays(load_checkpoint(run / CHECKPOINT)[0])
    assert stats is not None
    probes = stats.w[:, :BASELINE].sum(axis=0)
    assert (probes > 0).all()
    assert stats.w[:, BASELINE].sum() > probes.sum()


@pytest.mark.slow
def test_probes_resume_bit_identical(trained_runs: TrainedRuns, pieces: tuple[
        Path, list[dict[str, np.ndarray]]]) -> None:
    """Resumed after the warm start and again after trial 3, with statistics held by then:
    the same checkpoint arrays as the straight run."""
    out, (_, after_third) = pieces
    assert after_third["action_stats_w"].sum() > 0.0
    assert_same_checkpoint(trained_runs.get(TrainConfig(**TINY)), out, "action_stats_s")


@pytest.mark.slow
def test_export_safe(trained_runs: TrainedRuns, tmp_path: Path,
                     capsys: pytest.CaptureFixture[str]) -> None:
    """--safe writes one-hot q-max tables whose consequents are the expert's except the
    reported changes; the engine loads them. A run without probes is refused."""
    import engine_c
    from engine_c.tables import read_tables
    from mirosot.cli import main
    from sim.engine_team import expert_consequents

    run = str(trained_runs.get(TrainConfig(**TINY)))
    out = tmp_path / "safe.bin"
    assert main(["export", run, "--safe", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["form"] == "safe" and summary["n_joint_teammates"] == 0
    tables = read_tables(out.read_bytes())
    expert = expert_consequents()
    changed = {c["rule"]: c["to"] for c in summary["safe"]["changes"]}
    assert summary["rules_changed_from_default"] == len(changed)
    want = expert.copy()
    for rule, to in changed.items():
        want[rule] = to
    assert np.array_equal(tables.consequents, want)
    engine_c.Engine(out.read_bytes())
    # without probes, trained one trial past the warm start (where a probing run has
    # statistics: test_probes_resume_bit_identical)
    plain = trained_runs.get(TrainConfig(**{**TINY, "probe_rate": 0.0}), stop_after=3)
    assert main(["export", str(plain), "--safe", "--out", str(out)]) == 2
    assert "probe_rate > 0" in capsys.readouterr().err
    assert "action_stats_s" not in load_checkpoint(plain / CHECKPOINT)[0]
    assert main(["export", run, "--safe", "--confidence", "1.5", "--out", str(out)]) == 2
    assert "confidence" in capsys.readouterr().err
    assert main(["export", run, "--pool", run, "--out", str(out)]) == 2
    assert "need --safe" in capsys.readouterr().err


@pytest.mark.slow
def test_export_safe_pools_runs(trained_runs: TrainedRuns, tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    """--pool adds another run's units (the tested count can only grow); runs whose probes
    mean something else (another hold length) are refused (the refusal reads the configs:
    the other run's untrained start is enough)."""
    from mirosot.cli import main

    a = str(trained_runs.get(TrainConfig(**TINY)))
    b = str(trained_runs.get(TrainConfig(**{**TINY, "seed": 6})))
    c = str(trained_runs.get(TrainConfig(**{**TINY, "explore_hold": 6}), stop_after=0))
    out = str(tmp_path / "t.bin")
    summaries = []
    for extra in ([], ["--pool", b]):
        assert main(["export", a, "--safe", "--min-units", "2", *extra, "--out", out]) == 0
        summaries.append(json.loads(capsys.readouterr().out)["safe"])
    assert summaries[1]["probes_weight"] > summaries[0]["probes_weight"]
    assert summaries[1]["pooled_runs"] == [b]
    assert main(["export", a, "--safe", "--pool", c, "--out", out]) == 2
    assert "explore_hold" in capsys.readouterr().err


def test_effective_units_and_null_check() -> None:
    """Two units of weight 1 and one of weight 0.01 are worth about 2 units; the expert
    probes' t values are reported as the null check."""
    w = np.zeros((3, N_RULES, COLUMNS))
    w[0], w[1], w[2] = 1.0, 1.0, 0.01
    stats = _stats_from_units(w * 2.0, w)
    assert np.allclose(stats.effective_units(), 2.01**2 / 2.0001)
    rng = np.random.default_rng(4)
    wu = rng.uniform(0.2, 1.0, size=(60, N_RULES, COLUMNS))
    result = safe_consequents(_stats_from_units(rng.normal(size=wu.shape) * wu, wu),
                              np.ones(N_RULES, dtype=np.int64), 0.95, 20)
    count, mean, sd = result.null_t
    assert count == N_RULES and abs(mean) < 0.15 and 0.85 < sd < 1.15


def test_probe_config_refusals() -> None:
    with pytest.raises(ValueError, match="probe_rate"):
        TrainConfig(probe_rate=1.5)
    with pytest.raises(ValueError, match="probe_rate > 0 needs selection"):
        TrainConfig(probe_rate=0.1, selection="eq26")
    with pytest.raises(ValueError, match="action_stats_gamma"):
        TrainConfig(action_stats_gamma=-0.1)
    with pytest.raises(ValueError, match="probe_rate > 0 needs workers = 1"):
        TrainConfig(probe_rate=0.1, selection="qmax", workers=2)

    assert_parallel_refused(TrainConfig(**TINY), "one process")


def test_committed_probe_config_is_frozen_and_probes() -> None:
    """host_trainer/configs/probe.toml loads, probes, and cannot move the expert decisions:
    without a warm start the expert actions hold q = 0 and the others -1000; a bound on the
    drift of any entry over the whole run (every decision of every match updating it by
    lr x 2000, |TD error| <= 1000 plus the trace sum <= 1 / (1 - gamma lambda) <= 2) stays
    far below that gap. The recorded run g1 drifted by 4e-4 at most."""
    root = Path(__file__).resolve().parents[1]
    cfg = TrainConfig.from_toml(root / "host_trainer" / "configs" / "probe.toml")
    assert cfg.probe_rate > 0.0 and cfg.workers == 1 and cfg.initial_policy == "expert"
    assert cfg.warm_start_trials == 0 and cfg.initial_q - cfg.initial_expert_q == -1000.0
    updates = cfg.trials * cfg.matches * cfg.frames_per_trial / cfg.decision_frames
    assert max(cfg.lr_start, cfg.lr_end) * updates * 2000.0 < 10.0


def test_a_probe_holds_even_the_greedy_action() -> None:
    """A probe starts a hold of its action although it equals the greedy one (a plain
    exploratory draw of the greedy action does not); held ticks are not probed again."""
    from host_trainer.training.rollout import ExplorationHold

    hold = ExplorationHold(1, 4)
    decided = np.ones((1, 4), dtype=bool)
    greedy = np.array([[2, 2, 2, 2]])
    hold.update(np.array([[2, 2, 5, 2]]), greedy, decided,
                probed=np.array([[True, False, False, False]]))
    assert hold.held().tolist() == [[True, False, True, False]]
    assert hold.forced().tolist() == [[2, 0, 5, 0]]
    hold.update(greedy, greedy, decided, probed=np.array([[True, True, False, False]]))
    assert hold.left.tolist() == [[2, 3, 2, 0]]  # agent 0 still in its first hold


@pytest.mark.slow
def test_export_safe_balance_and_guard(trained_runs: TrainedRuns, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """--balance groups the runs by the opponents they played (their curricula: a and c
    the four tiers, b tier2 alone); --guard adds guard groups and every change or candidate
    reports its t value per group. Refused: a run given twice, a guard that played the
    gated runs' opponents, either option without --safe."""
    from mirosot.cli import main

    tiers = "tier1+tier2+tier3+tier4"
    a, b, c = (str(trained_runs.get(TrainConfig(**{**TINY, **extra}))) for extra in (
        {}, {"seed": 6, "curriculum": ["tier2"]}, {"seed": 6}))
    out = str(tmp_path / "t.bin")
    base = ["export", a, "--safe", "--min-units", "2", "--out", out]
    assert main([*base, "--pool", b, "--pool", c, "--balance"]) == 0
    safe = json.loads(capsys.readouterr().out)["safe"]
    assert safe["balance"] is True and safe["guards"] == {}
    assert {k: v["runs"] for k, v in safe["groups"].items()} == {tiers: [a, c], "tier2": [b]}
    assert main([*base, "--guard", b]) == 0
    safe = json.loads(capsys.readouterr().out)["safe"]
    assert list(safe["guards"]) == ["tier2"] and safe["balance"] is False
    assert safe["strongest"], "a 4-trial run has candidates at 2 effective units"
    for entry in safe["changes"] + safe["strongest"]:
        assert set(entry["t_by_group"]) == {tiers, "tier2"}
    for extra, message in ((["--pool", a], "given twice"),
                           (["--guard", c], "pool them instead")):
        assert main([*base, *extra]) == 2
        assert message in capsys.readouterr().err
    assert main(["export", a, "--balance", "--out", out]) == 2
    assert "need --safe" in capsys.readouterr().err
    assert main([*base, "--confirm", b, "--candidates", "3"]) == 0
    confirm = json.loads(capsys.readouterr().out)["safe"]["confirm"]
    assert confirm["runs"] == [b] and 0 < len(confirm["screened"]) <= 3
    assert main([*base, "--candidates", "3"]) == 2
    assert "needs --confirm" in capsys.readouterr().err
    assert main([*base, "--guard-t", "0"]) == 2
    assert "needs --guard" in capsys.readouterr().err
    assert main([*base, "--guard", b, "--t-min", "1", "--guard-t", "0"]) == 0
    safe = json.loads(capsys.readouterr().out)["safe"]
    assert safe["z"] == 1.0 and safe["t_min"] == 1.0 and safe["guard_t"] == 0.0
