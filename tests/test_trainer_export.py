"""Export -> engine round trip: tables from a run's checkpoint, loaded and played by the
C engine, decide as the float policy does; --compact; the generated C source."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import engine_c
from engine_c.tables import read_tables
from host_trainer.evaluation.evaluate import play_evaluation
from host_trainer.evaluation.float_policy import FloatPolicy
from host_trainer.evaluation.quantize_report import agreement_report
from host_trainer.method.config import TrainConfig
from host_trainer.tools.export import (
    c_identifier,
    export_state,
    export_tables,
    float_policy,
    load_run,
    policy_pnn,
    write_c_source,
)
from host_trainer.training.tables import Q_TARGET, greedy_consequents
from host_trainer.training.train import Trainer
from mirosot.cli import main
from sim.engine_team import expert_consequents

ENGINE = Path(engine_c.__file__).parent


def make_run(out: Path, seed: int = 0, m: int = 3, same_agents: bool = True,
             selection: str = "eq26") -> Trainer:
    """A checkpoint as a trained run writes it, with q of a trained table's scale (random,
    so that no rule is a tie) and PNN samples near states the engine sees."""
    cfg = TrainConfig(seed=seed, matches=1, trials=10, n_joint_teammates=m,
                      decision_frames=4, selection=selection, pnn_sigma=0.3)
    tr = Trainer(cfg, out)
    rng = np.random.default_rng(seed)
    q = rng.normal(0.0, 3.0, tr.learner.fq.q.shape[1:])
    tr.learner.fq.q[:] = q[None] if same_agents else rng.normal(0.0, 3.0, tr.learner.fq.q.shape)
    x = np.clip(rng.normal(0.45, 0.15, (60, 24)), 0.0, 1.0)
    acts = rng.integers(1, 7, 60)
    tr.learner.pnn.add(x, acts, rng.integers(0, 4, 60), np.full(60, 5.0), 1.0)
    tr.learner.pnn.count_actions(rng.integers(1, 7, 500))
    tr.learner.pnn.record_rewards(np.arange(1, 7), np.array([3.0, -2.0, 1.0, 0.5, -4.0, 2.0]))
    tr.trial = 10
    out.mkdir(parents=True, exist_ok=True)
    tr.save()
    return tr


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("run")
    make_run(d)
    return d


def test_full_export_holds_the_run(run_dir: Path) -> None:
    data, summary = export_tables(run_dir)
    t = read_tables(data)
    run = load_run(run_dir)
    assert t.n_joint_teammates == 3 and t.q_values is not None
    scale = summary["q_scale"]
    assert scale > 0 and np.abs(t.q_values).max() == pytest.approx(Q_TARGET, abs=1e-4)
    # q block 1:1 with the trainer's layout, scaled, within half an LSB
    np.testing.assert_allclose(t.q_values, scale * run.shared_q.reshape(729, -1),
                               atol=0.5 / 65536 + 1e-12)
    pnn, moved, settled = policy_pnn(run)
    # random q: the samples' classes were stale
    assert summary["pnn_relabelled"] == moved > 0
    assert summary["pnn_relabel_settled"] == settled
    assert [s.shape[0] for s in t.pnn_samples] == [int(v) for v in pnn.n]
    np.testing.assert_allclose(np.concatenate(t.pnn_samples),
                               np.concatenate(pnn.stored()), atol=0.5 / 65536)
    assert t.pnn_class_counts.tolist() == run.pnn.class_count.tolist()
    np.testing.assert_allclose(t.pnn_losses, run.pnn.losses(), atol=0.5 / 65536)
    p = t.params
    assert p["decision_period"] == 4 and p["selection_mode"] == 0
    assert p["pnn_sigma"] == pytest.approx(0.3, abs=1e-4)
    assert p["rule_prune"] == pytest.approx(run.config.rule_prune, abs=1e-4)
    engine_c.Engine(data)  # the C loader accepts it


def test_exported_samples_are_labelled_by_the_exported_policy(tmp_path: Path) -> None:
    """Independent learners (the policy does not depend on the posteriors): after the
    export's relabelling every PNN sample sits in the class of the action the exported
    greedy policy takes in its state; none was lost (60 samples, no class over 64)."""
    from host_trainer.training.rollout import Learner

    make_run(tmp_path, m=0)
    run = load_run(tmp_path)
    pnn, moved, settled = policy_pnn(run)
    assert moved > 0 and settled
    assert int(pnn.n.sum()) == int(run.pnn.n.sum()) == 60
    learner = Learner(run.config)
    learner.fq.q[:] = run.shared_q[None]
    learner.pnn = pnn
    for k, x in enumerate(pnn.stored()):
        if x.shape[0] == 0:
            continue
        agents = pnn.sample_agent[k, : x.shape[0]]
        assert np.all(learner.preferred(x, agents) == k + 1)
    assert np.array_equal(run.pnn.samples, load_run(tmp_path).pnn.samples)  # run untouched


def test_one_relabelling_serves_the_tables_and_the_float_policy(run_dir: Path) -> None:
    """export_state (what `mirosot report` uses) writes the bytes export_tables writes and
    hands back the PNN inside them; the float policy built on it is export.float_policy's."""
    run = load_run(run_dir)
    data, summary, pnn = export_state(run)
    assert (data, summary) == export_tables(run_dir)
    t = read_tables(data)
    np.testing.assert_allclose(np.concatenate(t.pnn_samples), np.concatenate(pnn.stored()),
                               atol=0.5 / 65536)
    a, b = float_policy(run, pnn=pnn), float_policy(run_dir)
    s = np.random.default_rng(3).uniform(0.0, 1.0, (40, 4, 6))
    assert np.array_equal(a.decide(s), b.decide(s))
    np.testing.assert_array_equal(a.posteriors(s), b.posteriors(s))


def test_engine_decides_as_the_float_policy(run_dir: Path) -> None:
    """Recorded states of a short match: the fixed-point decision vs the float policy."""
    data, _ = export_tables(run_dir)
    played = play_evaluation(data, "tier2", 1, 5, seconds=10.0)
    assert len(played.log) > 50
    rep = agreement_report(float_policy(run_dir), [played.log])
    assert rep["decisions"] > 200
    # the policy stage (strengths, Eq 12-13 marginalisation, Eq 15/26) within 1 %
    assert rep["agreement_given_posteriors"] >= 0.99
    # end to end the fixed-point PNN's posteriors differ where class densities fall
    # below Q16 resolution (docs/training.md, "Export and evaluation"): reported, with
    # the posterior error, not bounded here
    # the counts agree with the confusion matrix (float action x engine action)
    confusion = np.array(rep["confusion"])
    assert confusion.sum() == rep["decisions"] and np.trace(confusion) == rep["agree"]
    assert rep["agreement"] == rep["agree"] / rep["decisions"]
    assert set(rep["posterior_error"]) == {"p50", "p90", "p99", "max"}
    # every decision's fixed-point posteriors within a few Q16 LSB of the float PNN's
    # (benchmarks/engine.md: max 4.8e-5 over make_run seeds 0-3; 3.9e-5 here)
    assert rep["posterior_error"]["max"] <= 2e-4


def test_compact_export_is_the_greedy_consequents(run_dir: Path) -> None:
    data, summary = export_tables(run_dir, compact=True)
    t = read_tables(data)
    assert t.q_values is None and summary["form"] == "compact"
    run = load_run(run_dir)
    flat = run.shared_q.reshape(729, -1)
    # the own action of the maximum joint action, rule by rule (Sect. 2.3)
    want = np.argmax(flat, axis=1) // 216 + 1
    assert t.consequents.tolist() == want.tolist()
    played = play_evaluation(data, "tier1", 1, 2, seconds=10.0)
    rep = agreement_report(float_policy(run_dir, compact=True), [played.log])
    assert rep["agreement"] >= 0.99


def test_vote_export_is_the_greedy_consequents_voted(run_dir: Path, tmp_path: Path) -> None:
    """--vote: the greedy consequents as one-hot q with q-max selection and no teammates;
    a run whose greedy consequents are the expert rules then decides as the expert team."""
    from sim.engine_team import expert_consequents, expert_tables

    data, summary = export_tables(run_dir, vote=True)
    t = read_tables(data)
    want = greedy_consequents(load_run(run_dir).shared_q, expert_consequents())
    assert summary["form"] == "vote" and summary["n_joint_teammates"] == 0
    assert t.consequents.tolist() == want.tolist() and t.params["selection_mode"] == 1
    assert t.n_joint_teammates == 0
    one_hot = np.zeros((729, 6))
    one_hot[np.arange(729), want - 1] = 1.0
    np.testing.assert_array_equal(t.q_values, one_hot)
    with pytest.raises(ValueError, match="choose one"):
        export_tables(run_dir, compact=True, vote=True)
    tr = make_run(tmp_path, seed=6, m=1)
    cons = expert_consequents()
    tr.learner.fq.q[:] = -1.0
    tr.learner.fq.q[:, np.arange(729), cons - 1, 2] = 4.0  # the expert action's best entry
    tr.save()
    voted, _ = export_tables(tmp_path, vote=True)
    played = play_evaluation(expert_tables(), "tier2", 1, 3, seconds=10.0)
    rep = agreement_report(FloatPolicy.from_tables(voted), [played.log])
    assert rep["decisions"] > 100 and rep["agreement"] == 1.0


def test_greedy_consequents_hand_case() -> None:
    q = np.zeros((729, 6, 36))
    q[5, 2, 7] = 1.0  # rule 5: best joint action has own action 3
    q[6, :, :] = -1.0
    q[6, 4, 0] = -0.5  # rule 6: all negative, the largest is own action 5
    q[7, 1, 3] = q[7, 3, 3] = 2.0  # rule 7: a tie goes to the lower action (2)
    fallback = expert_consequents()
    got = greedy_consequents(q, fallback)
    assert (got[5], got[6], got[7]) == (3, 5, 2)
    untouched = [j for j in range(729) if j not in (5, 6, 7)]
    assert got[untouched].tolist() == fallback[untouched].tolist()  # constant q: expert rule


def test_agents_that_differ_export_their_mean(tmp_path: Path) -> None:
    make_run(tmp_path, seed=3, m=1, same_agents=False)
    data, summary = export_tables(tmp_path, scale_q=False)
    run = load_run(tmp_path)
    assert summary["agent_spread"] > 0 and summary["q_scale"] == 1.0
    np.testing.assert_allclose(read_tables(data).q_values,
                               run.q.mean(axis=0).reshape(729, 36), atol=0.5 / 65536)


def test_qmax_run_exports_selection_mode(tmp_path: Path) -> None:
    make_run(tmp_path, seed=4, m=1, selection="qmax")
    data, _ = export_tables(tmp_path)
    assert read_tables(data).params["selection_mode"] == 1
    played = play_evaluation(data, "tier1", 1, 1, seconds=8.0)
    rep = agreement_report(float_policy(tmp_path), [played.log])
    assert rep["agreement_given_posteriors"] >= 0.99


def test_cli_export_and_bad_input(run_dir: Path, tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "team.bin"
    assert main(["export", str(run_dir), "--out", str(out), "--compact"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["form"] == "compact" and out.stat().st_size == summary["bytes"]
    engine_c.Engine(out.read_bytes())
    with pytest.raises(SystemExit):  # argparse: --compact and --vote exclude each other
        main(["export", str(run_dir), "--out", str(out), "--compact", "--vote"])
    capsys.readouterr()
    # no run there, an empty directory, a corrupted checkpoint: clear errors, exit 2
    assert main(["export", str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["export", str(empty), "--out", str(out)]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "checkpoint.npz").write_bytes(b"not a zip file")
    assert main(["export", str(bad), "--out", str(out)]) == 2
    assert "not a readable checkpoint" in capsys.readouterr().err


def test_c_identifier() -> None:
    assert c_identifier("out/team-1.c") == "team_1_tables"
    assert c_identifier("9x.c") == "t_9x_tables"


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_c_source_compiles_links_and_loads(run_dir: Path, tmp_path: Path) -> None:
    data, _ = export_tables(run_dir, compact=True)
    c_path, h_path = write_c_source(data, tmp_path / "team.c")
    assert h_path.name == "team.h"
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "team.h"\n#include "tables.h"\n'
        "int main(void) {\n  mirosot_tables_t t;\n"
        "  int rc = mirosot_tables_load(&t, team_tables, team_tables_len);\n"
        '  printf("%d %u\\n", rc, (unsigned)team_tables_len);\n  return rc == 0 ? 0 : 1;\n}\n')
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-iquote", str(ENGINE / "csrc"),
             "-I", str(tmp_path)]
    lib = ENGINE / "build" / "libmirosot.a"
    sources = sorted((ENGINE / "csrc").glob("*.c"))
    fresh = lib.is_file() and all(lib.stat().st_mtime >= s.stat().st_mtime
                                  for s in [*sources, *(ENGINE / "csrc").glob("*.h")])
    link = [str(lib)] if fresh else [str(s) for s in sources]  # the Makefile's lib if current
    exe = tmp_path / "load_tables"
    cmd = ["gcc", *flags, str(tmp_path / "main.c"), str(c_path), *link, "-o", str(exe)]
    build = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr
    ran = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    assert ran.returncode == 0 and ran.stdout.split() == ["0", str(len(data))]
    # the array holds the very bytes of the .bin
    body = c_path.read_text().split("{", 1)[1].split("}", 1)[0]
    assert bytes(int(v, 16) for v in body.replace("\n", "").split(",") if v.strip()) == data
