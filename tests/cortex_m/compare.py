"""Compare the Cortex-M test program's results with the x86 engine's, word by word.

    python tests/cortex_m/compare.py VEC_DIR TARGET_OUT.bin [LABEL]

VEC_DIR is make_vectors.py's output (expected.bin, layout.json); TARGET_OUT.bin the
cortex_m_out.bin that harness.c wrote through semihosting. Prints one line per section;
on a difference, the first differing record and field with both values, and how many
words differ. Exit status 1 when anything differs (or the file is short), else 0.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def compare(vec_dir: Path, target: Path, label: str = "target") -> int:
    layout = json.loads((vec_dir / "layout.json").read_text())
    want = np.fromfile(vec_dir / "expected.bin", dtype="<i4")
    got = np.fromfile(target, dtype="<i4") if target.is_file() else np.zeros(0, "<i4")
    failed = 0
    if got.size != want.size:
        print(f"FAIL {label}: {got.size} result words, x86 {want.size}")
        failed = 1
    for sec in layout["sections"]:
        a, n, rec = sec["offset"], sec["words"], sec["record"]
        w, g = want[a:a + n], got[a:a + n]
        if g.size < n:
            print(f"FAIL {label} {sec['name']}: only {g.size} of {n} words written")
            failed = 1
            continue
        diff = np.flatnonzero(w != g)
        if diff.size == 0:
            print(f"OK   {label} {sec['name']}: {n} words ({n // rec} records) bit-identical")
            continue
        i = int(diff[0])
        field = sec["fields"][i % rec] if len(sec["fields"]) == rec else f"word {i % rec}"
        print(f"FAIL {label} {sec['name']}: {diff.size} of {n} words differ; first: record "
              f"{i // rec}, {field}: target {int(g[i])}, x86 {int(w[i])}")
        failed = 1
    return failed


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit("usage: compare.py VEC_DIR TARGET_OUT.bin [LABEL]")
    sys.exit(compare(Path(sys.argv[1]), Path(sys.argv[2]), *sys.argv[3:]))
