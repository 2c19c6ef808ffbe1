"""`mirosot report` and the Fig. 7-11 plots: from a real (tiny) training run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from host_trainer.config import TrainConfig
from host_trainer.plots import FIGURES, load_metrics, write_plots
from host_trainer.train import run_training
from mirosot.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("tiny")
    cfg = TrainConfig(seed=2, matches=1, trials=2, trial_seconds=4.0, eval_period=1,
                      checkpoint_period=1, sharing_period=1, n_joint_teammates=1,
                      curriculum=["tier1", "tier2"], promote_min_trials=1,
                      promote_win_rate=0.0)
    run_training(cfg, d, progress=False)
    return d


def test_plots_from_metrics(run_dir: Path, tmp_path: Path) -> None:
    rows = load_metrics(run_dir)
    assert len(rows) == 2
    paths = write_plots(rows, tmp_path)
    assert sorted(p.name for p in paths) == sorted(FIGURES)
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 5000


def test_plots_accept_csv_and_undefined_values(tmp_path: Path) -> None:
    (tmp_path / "metrics.csv").write_text(
        "trial,tier,prediction_accuracy,goal_diff_per_match,possession,ball_in_opponent_half,"
        "success_clear,success_intercept,success_shoot,success_pass\n"
        "10,tier1,nan,0.5,0.6,0.4,nan,0.2,0.1,0.0\n20,tier2,0.7,-1,0.5,0.5,0.3,nan,0.2,0.1\n")
    rows = load_metrics(tmp_path)
    assert rows[0]["prediction_accuracy"] is None and rows[1]["tier"] == "tier2"
    assert len(write_plots(rows, tmp_path / "png")) == 5


def test_no_metrics_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match="no metrics"):
        load_metrics(tmp_path)
    (tmp_path / "metrics.json").write_text("[]")
    with pytest.raises(ValueError, match="no evaluation period"):
        load_metrics(tmp_path)
    assert main(["report", str(tmp_path / "none"), "--out", str(tmp_path / "r")]) == 2
    assert "mirosot report:" in capsys.readouterr().err


def test_report_directory(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    assert main(["report", str(run_dir), "--out", str(out), "--matches", "1",
                 "--seconds", "4"]) == 0
    md = (out / "report.md").read_text()
    assert "Table 1" in md and all(f"| {t} |" in md for t in ("tier1", "tier2", "tier3",
                                                                "tier4"))
    for name in FIGURES:
        assert f"({name})" in md and (out / name).read_bytes()[:8] == PNG
    page = (out / "replay.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "tier1" in page
    assert "<img" in (out / "report.html").read_text()
    ev = json.loads((out / "eval.json").read_text())
    assert set(ev["opponents"]) == {"tier1", "tier2", "tier3", "tier4"}
    q = json.loads((out / "quantize.json").read_text())
    assert q["decisions"] > 0 and 0.0 <= q["agreement"] <= 1.0
    assert (out / "team.bin").stat().st_size > 0
