"""Footprint and cost of the engine and the decoder on Cortex-M, from one run of
engine_c/cortex_m/run.sh (benchmarks/embedded.md explains every number).

    python tests/cortex_m/cost.py VEC_DIR BUILD_DIR [--json OUT.json]

Reads BUILD_DIR/{m3,m4}-O2/cortex_m_cost.bin (harness.c: the calibration loop's SysTick
ticks, then per team and frame the step's ticks and stack bytes, then the aggregated
costs and three struct sizes) and BUILD_DIR/*/sizes.txt (arm-none-eabi-size of the
footprint programs). Instructions = ticks x 40 (QEMU -icount shift=0: 1 ns of virtual
time per instruction; SysTick on the 25 MHz MPS2 core clock); the calibration loop of
100,000 instructions must read exactly 2,500 ticks, or the numbers are refused.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

INSNS_PER_TICK = 40
CALIBRATION_INSNS = 25000 * 4  # harness.c: 25000 passes of subs, nop, nop, bne
F_CPU_HZ = 168e6
RECORD = 131


def _sizes(path: Path) -> dict[str, dict[str, int]]:
    out = {}
    for line in path.read_text().splitlines()[1:]:
        text, data, bss, _dec, _hex, name = line.split()
        out[Path(name).stem] = {"text": int(text), "data": int(data), "bss": int(bss)}
    return out


def footprint(build: Path) -> dict[str, Any]:
    """Flash (text + data) and static RAM (data + bss) of the engine and of the decoder:
    the footprint programs minus the baseline (startup, semihosting, the 64 KB stack)."""
    out: dict[str, Any] = {}
    for cfg in ("m3-O2", "m4-O2", "m3-Os", "m4-Os"):
        s = _sizes(build / cfg / "sizes.txt")
        base = s["baseline"]
        for prog, key in (("footprint", "engine"), ("footprint_radio", "decoder")):
            p = s[prog]
            out[f"{key}_{cfg}"] = {
                "flash_bytes": p["text"] + p["data"] - base["text"] - base["data"],
                "static_ram_bytes": p["data"] + p["bss"] - base["data"] - base["bss"]}
    return out


def decision_frames(vec: Path, layout: dict[str, Any], team: str) -> np.ndarray:
    """Frames where the team's engine took a decision (roles, features, PNN, policy)."""
    frames = np.fromfile(vec / "frames.bin", dtype="<u4").reshape(-1, 45)
    expected = np.fromfile(vec / "expected.bin", dtype="<i4")
    sec = next(s for s in layout["sections"] if s["name"] == f"engine_{team}")
    rec = expected[sec["offset"]:sec["offset"] + sec["words"]].reshape(-1, RECORD)
    f = sec["fields"]
    last = rec[:, f.index("roles.last_decision")].astype(np.uint32)
    return (last == frames[:, 44]) & (rec[:, f.index("last_state")] == 1) & \
        (rec[:, f.index("roles.decided")] == 1)


def run_cost(vec: Path, path: Path, layout: dict[str, Any]) -> dict[str, Any]:
    w = np.fromfile(path, dtype="<u4")
    n_teams, n_frames = len(layout["teams"]), layout["frames"]
    if int(w[0]) * INSNS_PER_TICK != CALIBRATION_INSNS:
        raise SystemExit(f"{path}: calibration read {w[0]} ticks, not "
                         f"{CALIBRATION_INSNS // INSNS_PER_TICK}: was QEMU run with "
                         "-icount shift=0?")
    per = w[1:1 + 2 * n_teams * n_frames].reshape(n_teams, n_frames, 2)
    agg = w[1 + 2 * n_teams * n_frames:].astype(np.int64)
    load, teams = agg[0:4], agg[4:4 + 4 * n_teams].reshape(n_teams, 4)
    radio, structs = agg[4 + 4 * n_teams:8 + 4 * n_teams], agg[8 + 4 * n_teams:]
    out: dict[str, Any] = {"engine_t_bytes": int(structs[0]), "tables_t_bytes": int(structs[1]),
                           "radio_robot_t_bytes": int(structs[2])}
    for t, name in enumerate(layout["teams"]):
        insns = per[t, :, 0].astype(np.int64) * INSNS_PER_TICK
        dec = decision_frames(vec, layout, name)
        out[f"step_{name}"] = {
            "insns_p50": float(np.percentile(insns, 50)),
            "insns_p99": float(np.percentile(insns, 99)),
            "insns_max": int(insns.max()),
            "insns_mean": float(insns.mean()),
            "decision_frames": int(dec.sum()),
            "decision_insns_p50": float(np.percentile(insns[dec], 50)),
            "decision_insns_max": int(insns[dec].max()),
            "other_insns_p50": float(np.percentile(insns[~dec], 50)),
            "stack_max_bytes": int(per[t, :, 1].max()),
            "us_p99_at_168MHz_cpi1": float(np.percentile(insns, 99)) / F_CPU_HZ * 1e6,
            "us_max_at_168MHz_cpi1": int(insns.max()) / F_CPU_HZ * 1e6,
        }
        assert int(teams[t, 0]) == n_frames
    out["tables_load"] = {"calls": int(load[0]), "stack_max_bytes": int(load[1]),
                          "insns_max": int(load[2]) * INSNS_PER_TICK,
                          "insns_total": int(load[3]) * INSNS_PER_TICK}
    out["radio_rx_byte"] = {"calls": int(radio[0]), "stack_max_bytes": int(radio[1]),
                            "insns_max": int(radio[2]) * INSNS_PER_TICK,
                            "insns_mean": int(radio[3]) * INSNS_PER_TICK / int(radio[0])}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("vec", type=Path)
    ap.add_argument("build", type=Path)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    layout = json.loads((a.vec / "layout.json").read_text())
    result: dict[str, Any] = {"frames": layout["frames"], "teams": layout["teams"],
                              "table_bytes": dict(zip(layout["teams"], layout["team_bytes"],
                                                      strict=True)),
                              "footprint": footprint(a.build)}
    for core in ("m3", "m4"):
        result[core] = run_cost(a.vec, a.build / f"{core}-O2" / "cortex_m_cost.bin", layout)
    for core in ("m3", "m4"):
        for name in layout["teams"]:
            s = result[core][f"step_{name}"]
            print(f"cost {core} {name}: step p50 {s['insns_p50']:.0f} / p99 {s['insns_p99']:.0f}"
                  f" / max {s['insns_max']} instructions (p99 {s['us_p99_at_168MHz_cpi1']:.0f} us"
                  f" at 168 MHz, CPI 1), stack {s['stack_max_bytes']} B")
    fp = result["footprint"]
    print(f"footprint m4 -O2: engine {fp['engine_m4-O2']['flash_bytes']} B flash, "
          f"{fp['engine_m4-O2']['static_ram_bytes']} B RAM; decoder "
          f"{fp['decoder_m4-O2']['flash_bytes']} B flash, "
          f"{fp['decoder_m4-O2']['static_ram_bytes']} B RAM")
    if a.json is not None:
        a.json.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
