"""The ablation runner (host_trainer/tools/ablate.py) and the `teammate_prediction` option."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from host_trainer.method import fql
from host_trainer.method.config import TrainConfig
from host_trainer.method.sharing import sharing_due
from host_trainer.tools.ablate import (
    ABLATION_BASE,
    QUICK_BASE,
    QUICK_EVAL_MATCHES,
    QUICK_EVAL_SECONDS,
    markdown,
    other_sharing_periods,
    run_ablations,
    variants,
)
from host_trainer.training.rollout import Learner


def test_teammate_prediction_is_validated() -> None:
    assert TrainConfig().teammate_prediction == "pnn"
    with pytest.raises(ValueError, match="TrainConfig.teammate_prediction"):
        TrainConfig(teammate_prediction="none")


def test_uniform_option_gives_uniform_teammate_weights_eq12_13() -> None:
    learner = Learner(TrainConfig(n_joint_teammates=2, teammate_prediction="uniform"))
    # a PNN that would predict something definite must be ignored
    learner.pnn.samples[2, 0] = 0.5
    learner.pnn.n[2] = 1
    learner.pnn.class_count[2] = 10
    s = np.random.default_rng(0).random((3, 4, 6))
    _, post = learner.posteriors(s)
    assert np.array_equal(post, np.full((3, 4, 6), 1.0 / 6.0))
    w = fql.teammate_weights(learner.fq.teammate_posteriors(post, 0))
    assert w.shape == (3, 36) and np.allclose(w, 1.0 / 36.0)  # P^2 P^3 = 1/6 * 1/6
    # Eq 13 by hand: q(j=7, a=4, teammate joint index k) = k -> sum_k k/36 = 35/2
    learner.fq.q[0, 7, 4, :] = np.arange(36.0)
    qm = learner.fq.marginals(post)
    assert qm[:, 0, 7, 4] == pytest.approx([17.5] * 3)
    # with the PNN the same stored sample makes the weights one-hot (class 3 only)
    pnn_learner = Learner(TrainConfig(n_joint_teammates=2))
    pnn_learner.pnn.load_arrays(learner.pnn.state_arrays())
    _, post_pnn = pnn_learner.posteriors(s)
    assert np.allclose(post_pnn[..., 2], 1.0)


def test_sharing_period_zero_never_shares() -> None:
    assert not any(sharing_due(t, 0) for t in range(100))
    assert [t for t in range(1, 13) if sharing_due(t, 4)] == [4, 8, 12]


def test_variant_list_is_the_issues() -> None:
    base = TrainConfig.from_dict(dict(ABLATION_BASE))
    vs = variants(base)
    assert [v.name for v in vs] == ["full", "uniform_teammates", "no_sharing", "sharing_1",
                                    f"sharing_{2 * base.sharing_period}", "selection_qmax",
                                    "independent"]
    changes = {v.name: v.changes for v in vs}
    assert changes["full"] == {}
    assert changes["uniform_teammates"] == {"teammate_prediction": "uniform"}
    assert changes["no_sharing"] == {"sharing_period": 0}
    assert changes["selection_qmax"] == {"selection": "qmax"}
    assert changes["independent"] == {"n_joint_teammates": 0}
    for v in vs:  # one change each, everything else the base
        cfg = v.config(base).to_dict()
        assert {k for k, val in cfg.items() if base.to_dict()[k] != val} == set(v.changes)
    other = variants(replace(base, selection="qmax"), replicates=2)
    assert "selection_eq26" in [v.name for v in other]
    assert [v.changes for v in other[-2:]] == [{"seed": base.seed + 1}, {"seed": base.seed + 2}]
    assert other_sharing_periods(1, 10) == [2, 4]
    assert other_sharing_periods(4, 6) == [1, 5]
    with pytest.raises(ValueError, match="sharing_period"):
        variants(replace(base, sharing_period=0))
    with pytest.raises(ValueError, match="n_joint_teammates"):
        variants(replace(base, n_joint_teammates=0))


# --- tiny ablations: the `--quick` CLI once, then a resumed call with more rows ----------

@dataclass
class QuickRun:
    out: Path  # the work directory both calls share
    record: Path
    summary: dict[str, Any]  # what `--json` printed
    stamps: dict[str, int]  # each variant's result.json mtime after the CLI call


@pytest.fixture(scope="module")
def quick_cli(tmp_path_factory: pytest.TempPathFactory) -> QuickRun:
    """`mirosot bench ablations --quick` (QUICK_BASE, 1 match of 1.5 s per tier) with no
    seed replicate and no expert row, into a work directory the next test resumes."""
    from mirosot.cli import main

    root = tmp_path_factory.mktemp("ablations")
    out, rec = root / "abl", root / "rec"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["bench", "ablations", "--quick", "--json", "--replicates", "0",
                     "--no-expert", "--record", str(rec), "--out", str(out)])
    assert code == 0
    stamps = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/result.json")}
    return QuickRun(out, rec, json.loads(printed.getvalue()), stamps)


@pytest.mark.slow
def test_bench_ablations_quick_cli(quick_cli: QuickRun,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    from mirosot.cli import main

    summary, rec = quick_cli.summary, quick_cli.record
    assert summary["command"].startswith("mirosot bench ablations --quick")
    assert summary["base_config"] == TrainConfig.from_dict(dict(QUICK_BASE)).to_dict()
    assert summary["eval"]["matches"] == QUICK_EVAL_MATCHES
    assert summary["eval"]["seconds"] == QUICK_EVAL_SECONDS
    assert [r["name"] for r in summary["rows"]][:2] == ["full", "uniform_teammates"]
    assert summary["spread"] is None and "No seed replicate" in (rec / "ablations.md").read_text()
    assert json.loads((rec / "ablations.json").read_text()) == summary
    assert main(["bench", "ablations", "--quick", "--matches", "0"]) == 2
    assert "matches must be" in capsys.readouterr().err


def test_quick_without_out_works_in_a_temporary_directory(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """`--quick` without `--out` runs in a temporary directory, removed afterwards (the
    runner itself is replaced here: the real quick run is the slow test above)."""
    from host_trainer.tools import ablate
    from mirosot.cli import main

    seen: list[Path] = []

    def fake(base: TrainConfig, out: str | Path, **kw: Any) -> dict[str, Any]:
        assert Path(out).is_dir() and base == TrainConfig.from_dict(dict(QUICK_BASE))
        assert kw["matches"] == QUICK_EVAL_MATCHES and kw["seconds"] == QUICK_EVAL_SECONDS
        seen.append(Path(out))
        return {"command": kw["command"]}

    monkeypatch.setattr(ablate, "run_ablations", fake)
    assert main(["bench", "ablations", "--quick", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {
        "command": "mirosot bench ablations --quick --replicates 1"}
    assert len(seen) == 1 and seen[0].name.startswith("mirosot-ablations-")
    assert not seen[0].exists()


@pytest.mark.slow
def test_tiny_ablation_end_to_end_and_resume(quick_cli: QuickRun) -> None:
    """run_ablations on the CLI's work directory, with a seed replicate and the expert row:
    the six variants are found and not re-played, the two new rows are; a second call
    re-plays nothing."""
    from engine_c.tables import read_tables

    base = TrainConfig.from_dict(dict(QUICK_BASE))
    out = quick_cli.out
    summary = run_ablations(base, out, matches=QUICK_EVAL_MATCHES, seconds=QUICK_EVAL_SECONDS,
                            replicates=1, expert=True)
    names = [r["name"] for r in summary["rows"]]
    assert names == ["full", "uniform_teammates", "no_sharing", "sharing_2", "selection_qmax",
                     "independent", f"full_seed{base.seed + 1}", "expert"]
    # the CLI's variants were found, not trained or played again
    assert sorted(quick_cli.stamps) == sorted(names[:6])
    for name, stamp in quick_cli.stamps.items():
        assert (out / name / "result.json").stat().st_mtime_ns == stamp, name
    assert summary["rows"][:6] == quick_cli.summary["rows"]
    text = (out / "ablations.md").read_text()
    assert text == markdown(summary)
    for name in names:
        assert f"| {name} |" in text
    on_disk = json.loads((out / "ablations.json").read_text())
    assert on_disk["rows"] == summary["rows"] and on_disk["spread"] is not None
    for row in summary["rows"]:
        assert set(row["goal_diff_per_match"]) == {"tier1", "tier2", "tier3", "tier4"}
        assert row["name"] == "expert" or row["train_decision_steps_per_s"] > 0
    rows = {r["name"]: r for r in summary["rows"]}
    assert rows["uniform_teammates"]["prediction_accuracy"] is None
    # the uniform variant's tables carry no PNN: the engine falls back to uniform posteriors
    t = read_tables((out / "uniform_teammates" / "team.bin").read_bytes())
    assert sum(s.shape[0] for s in t.pnn_samples) == 0 and not t.pnn_class_counts.any()
    assert sum(s.shape[0] for s in read_tables((out / "full" / "team.bin").read_bytes())
               .pnn_samples) > 0
    # a second call finds every result and re-plays nothing
    stamp = (out / f"full_seed{base.seed + 1}" / "result.json").stat().st_mtime_ns
    again = run_ablations(base, out, matches=QUICK_EVAL_MATCHES, seconds=QUICK_EVAL_SECONDS,
                          replicates=1, expert=True)
    assert (out / f"full_seed{base.seed + 1}" / "result.json").stat().st_mtime_ns == stamp
    strip = ("train_wall_s", "train_cpu_s", "train_decision_steps_per_s", "eval_wall_s")
    assert ([{k: v for k, v in r.items() if k not in strip} for r in again["rows"]]
            == [{k: v for k, v in r.items() if k not in strip} for r in summary["rows"]])
