"""`mirosot bench all`: one run of every registered bench, one JSON object.

The runner's bookkeeping (a failed bench does not stop the others, the JSON says which
failed and why, --out writes the records, long benches are skipped in a full run) is
tested with a fake child runner; one test runs three real benches at their --quick size
through child processes (a few seconds). The real quick run of every bench takes about
a minute, too long for the suite: `mirosot bench all --quick --json` is its smoke run.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from mirosot import bench_all
from mirosot.cli import build_parser, main

CORE = ["sim", "engine", "train", "skills", "bridge"]


def registered() -> list[bench_all.Bench]:
    return list(build_parser().parse_args(["bench", "all"]).registered)


def fake_runner(fail: dict[str, tuple[int, str, str]]) -> bench_all.Runner:
    """A child runner: bench NAME prints {"bench": NAME, "argv": ...} unless listed in
    `fail` as (exit code, stdout, stderr)."""
    calls: list[list[str]] = []

    def run(argv: list[str], timeout_s: float) -> bench_all.Outcome:
        calls.append(argv)
        assert argv[:4] == [sys.executable, "-m", "mirosot", "bench"] and "--json" in argv
        name = argv[4]
        if name in fail:
            code, out, err = fail[name]
            return bench_all.Outcome(code, out, err, 0.01)
        return bench_all.Outcome(0, json.dumps({"bench": name, "argv": argv[3:]}) + "\n",
                                 "", 0.01)

    run.calls = calls  # type: ignore[attr-defined]
    return run


def test_every_registered_bench_is_known_to_all() -> None:
    benches = {b.name: b for b in registered()}
    assert set(CORE) <= set(benches) and "all" not in benches
    for b in benches.values():  # each has a smoke size: one of ours or its own --quick
        assert bench_all.skip_reason(b, quick=True, with_long=False) is None, b
    assert benches["skills"].record_flag and benches["train"].record_flag
    assert not benches["sim"].record_flag and benches["sim"].quick_flag
    assert not benches["bridge"].quick_flag


def test_failed_bench_is_reported_and_the_rest_still_run(tmp_path: Path) -> None:
    benches = [b for b in registered() if b.name in CORE]
    runner = fake_runner({"engine": (2, "", "mirosot bench engine: gcc not found\n"),
                          "bridge": (0, "not json\n", "")})
    result = bench_all.run_all(benches, quick=True, out=tmp_path, runner=runner)
    assert [c[4] for c in runner.calls] == CORE  # type: ignore[attr-defined]
    assert result["benches"] == CORE
    assert set(result["failed"]) == {"engine", "bridge"}
    assert "exit code 2" in result["failed"]["engine"]
    assert "gcc not found" in result["engine"]["error"]
    assert "not JSON" in result["bridge"]["error"]
    for name in ("sim", "train", "skills"):
        assert result[name]["ok"] and result[name]["record"]["bench"] == name
    # quick sizes, and --record DIR for the benches that write their own record
    assert result["sim"]["command"] == "mirosot bench sim --json --quick --repeats 1"
    assert result["skills"]["command"] == ("mirosot bench skills --json --runs 3 --record "
                                           f"{tmp_path}")
    # NAME.json for the benches that do not write their own, never for a failure
    assert json.loads((tmp_path / "sim.json").read_text())["bench"] == "sim"
    assert not (tmp_path / "engine.json").exists() and not (tmp_path / "bridge.json").exists()
    assert not (tmp_path / "skills.json").exists()  # the fake did not write it; the real does
    combined = json.loads((tmp_path / "all.json").read_text())
    assert combined["failed"] == result["failed"]
    for key in ("cpu_model", "cores", "python", "gcc", "numpy"):
        assert key in combined["machine"]
    assert combined["machine"]["cores"] >= 1 and combined["date"].endswith("+00:00")


def test_full_run_uses_recorded_sizes_and_skips_long_benches() -> None:
    benches = [bench_all.Bench("skills", record_flag=True), bench_all.Bench("sim", True),
               bench_all.Bench("ablations", True, True)]
    result = bench_all.run_all(benches, quick=False, runner=fake_runner({}))
    assert result["skills"]["command"] == "mirosot bench skills --json --runs 100 --seed 0"
    assert result["sim"]["command"] == "mirosot bench sim --json"
    assert result["benches"] == ["skills", "sim"] and "ablations" in result["skipped"]
    assert result["failed"] == {} and result["quick"] is False
    result = bench_all.run_all(benches, quick=True, runner=fake_runner({}))
    assert result["ablations"]["command"] == "mirosot bench ablations --json --quick"
    # a bench with no quick size is not run at its (maybe long) defaults in a quick run
    result = bench_all.run_all([bench_all.Bench("slow")], quick=True, runner=fake_runner({}))
    assert result["benches"] == [] and "no quick size" in result["skipped"]["slow"]


def test_cli_exit_code_and_json(monkeypatch: pytest.MonkeyPatch,
                                capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(bench_all, "run_child", fake_runner({"train": (1, "", "boom")}))
    assert main(["bench", "all", "--json"]) == 1
    result = json.loads(capsys.readouterr().out)
    assert set(CORE) <= set(result["benches"]) and all(n in result for n in CORE)
    assert list(result["failed"]) == ["train"] and "boom" in result["failed"]["train"]
    assert result["command"] == "mirosot bench all --json"
    assert main(["bench", "all", "--only", "sim,bridge"]) == 0
    assert "bridge" in capsys.readouterr().out  # the summary table
    assert main(["bench", "all", "--only", "sim,nope"]) == 2
    assert "unknown bench nope" in capsys.readouterr().err
    records = str(bench_all.RECORDS_DIR)
    assert main(["bench", "all", "--quick", "--out", records]) == 2  # would clobber them
    assert "smoke-size" in capsys.readouterr().err


def test_child_timeout_is_an_outcome(tmp_path: Path) -> None:
    """A child that would sleep an hour: run_child kills it at the timeout (the process
    is gone afterwards, checked by its pid) and reports the timeout as an outcome."""
    pid_file = tmp_path / "pid"
    code = (f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); "
            "time.sleep(3600)")
    outcome = bench_all.run_child([sys.executable, "-c", code], 0.5)
    assert outcome.exit_code == -9 and "timed out after" in outcome.stderr
    pid = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # killed and reaped, not left running


@pytest.mark.slow
def test_quick_real_benches_through_child_processes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    names = ["sim", "skills", "bridge"]
    code = main(["bench", "all", "--quick", "--json", "--only", ",".join(names),
                 "--out", str(tmp_path)])
    result = json.loads(capsys.readouterr().out)
    assert result["failed"] == {}, result["failed"]
    assert code == 0 and result["benches"] == names
    for name in names:
        assert result[name]["ok"] and isinstance(result[name]["record"], dict)
        assert json.loads((tmp_path / f"{name}.json").read_text()) == result[name]["record"]
    assert (tmp_path / "skills.md").read_text().startswith("# Skill scenarios")
    assert result["sim"]["record"]["physics_frames_per_s"] > 0
    assert 0.0 <= result["skills"]["record"]["scenarios"]["shoot_empty"]["success_rate"] <= 1.0
    assert result["bridge"]["record"]["frames_sent"] == 100
    assert json.loads((tmp_path / "all.json").read_text())["benches"] == names
