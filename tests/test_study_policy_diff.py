"""studies/policy_diff: deviations of learned tables from a reference team, and across tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from studies.policy_diff import policy_diff


def test_deviation_report_hand_case() -> None:
    ref = np.array([1, 1, 4, 4, 6])
    a = np.array([1, 1, 1, 4, 6])   # intercept -> shoot once
    b = np.array([1, 6, 1, 4, 6])   # the same change, and one other
    r = policy_diff.deviation_report(ref, {"a": a, "b": b})
    assert r["decisions"] == 5
    assert r["tables"]["a"]["deviation"] == pytest.approx(0.2)
    assert r["tables"]["b"]["deviation"] == pytest.approx(0.4)
    conf = np.array(r["tables"]["b"]["confusion"])
    assert conf[0, 3] == 1 and conf[5, 0] == 1 and conf.sum() == 5  # rows: table, cols: ref
    (pair,) = r["pairs"]
    assert pair["both_deviate"] == pytest.approx(0.2)
    assert pair["both_deviate_by_chance"] == pytest.approx(0.2 * 0.4)
    assert pair["same_deviation"] == pytest.approx(0.2)


def test_deviation_report_refuses_mismatched_lengths() -> None:
    with pytest.raises(ValueError, match="decisions"):
        policy_diff.deviation_report(np.array([1, 2]), {"a": np.array([1])})


def test_reference_against_itself_deviates_nowhere(tmp_path: Path) -> None:
    import engine_c

    data = engine_c.default_tables()
    path = tmp_path / "same.bin"
    path.write_bytes(data)
    out = tmp_path / "diff.json"
    rc = policy_diff.main([str(path), "--opponent", "tier1", "--matches", "1",
                           "--seconds", "5", "--json", str(out)])
    assert rc == 0
    report = json.loads(out.read_text())
    assert report["decisions"] > 0
    assert report["tables"][str(path)]["deviation"] == 0.0


def test_bad_table_path_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                         ) -> None:
    assert policy_diff.main([str(tmp_path / "missing.bin"), "--matches", "1"]) == 2
    assert "does not exist" in capsys.readouterr().err
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not tables")
    assert policy_diff.main([str(junk), "--matches", "1"]) == 2
