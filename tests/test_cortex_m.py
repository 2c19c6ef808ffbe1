"""The Cortex-M run's host side (engine_c/cortex_m/run.sh runs the targets themselves, in
.ci/run): the vectors hold the bad input they promise, compare.py names the first
difference, and check_build.sh refuses soft-float calls and FPU instructions."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
HERE = ROOT / "tests" / "cortex_m"


def _module(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"cortex_m_{name}", HERE / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


mv = _module("make_vectors")
compare = _module("compare")


def test_frames_hold_the_bad_input_of_the_engine_tests() -> None:
    f = mv.frames()
    assert f.shape[1] == mv.FRAME_WORDS and len(f) >= 1000
    seen = np.concatenate([f[:, [0]], f[:, 3:43:4]], axis=1)
    xy = np.concatenate([f[:, 1:3], f[:, 4:44:4], f[:, 5:44:4]], axis=1)
    counter = f[:, 44].astype(np.uint32).astype(np.int64)
    step = np.diff(counter) % 2**32
    assert (seen == 0).any() and (seen == 7).any() and (seen == -1).any()  # unseen, odd flags
    assert (xy == mv.INT32_MIN).any() and (xy == mv.INT32_MAX).any()      # absurd coordinates
    assert (np.abs(xy.astype(np.int64)) > 6000 * mv.Q).any()
    assert set(f[:, 43]) >= set(range(12)) | {-1, 12, 99, mv.INT32_MAX, mv.INT32_MIN}
    assert (step == 0).any() and (step > 2**31).any() and (step == 25).any()  # repeat, back
    assert (np.diff(counter) < -(2**31)).any()                               # wrap
    ours = f[:, 3:23].reshape(-1, 5, 4)
    ball = f[:, 1:3]
    on_robot = (np.abs(ours[:, :, 1:3] - ball[:, None, :]) <= 20 * mv.Q).all(axis=2).any(axis=1)
    assert on_robot.sum() >= 50                                              # ball inside a robot
    pairs = [(i, j) for i in range(5) for j in range(i + 1, 5)]
    overlap = np.array([(ours[:, i, 1:3] == ours[:, j, 1:3]).all(axis=1) for i, j in pairs])
    assert overlap.any(axis=0).sum() >= 50                                   # robots on each other


def test_record_field_names_cover_the_record() -> None:
    names = mv.engine_fields()
    assert len(names) == len(set(names)) == mv.ENGINE_RECORD_WORDS


def _vec(tmp: Path, words: list[int]) -> Path:
    (tmp / "expected.bin").write_bytes(np.array(words, dtype="<i4").tobytes())
    (tmp / "layout.json").write_text(json.dumps({"sections": [
        {"name": "tables", "offset": 0, "words": 2, "record": 1, "fields": ["load rc"]},
        {"name": "engine_x", "offset": 2, "words": 4, "record": 2, "fields": ["rc", "wheel"]},
    ]}))
    return tmp


def test_compare_names_the_first_difference(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    vec = _vec(tmp_path, [0, -9, 0, 5, 0, 7])
    out = tmp_path / "out.bin"
    out.write_bytes(np.array([0, -9, 0, 5, 0, 7], dtype="<i4").tobytes())
    assert compare.compare(vec, out) == 0
    out.write_bytes(np.array([0, -9, 0, 5, 0, 8], dtype="<i4").tobytes())
    assert compare.compare(vec, out, "m3") == 1
    assert "engine_x: 1 of 4 words differ; first: record 1, wheel: target 8, x86 7" in \
        capsys.readouterr().out
    out.write_bytes(np.array([0, -9, 0], dtype="<i4").tobytes())  # a run cut short
    assert compare.compare(vec, out) == 1
    assert compare.compare(vec, tmp_path / "missing.bin") == 1


CROSS = shutil.which("arm-none-eabi-gcc")


@pytest.mark.skipif(CROSS is None, reason="needs gcc-arm-none-eabi (engine_c/cortex_m/run.sh)")
@pytest.mark.parametrize("case", ["clean", "float", "fpu", "libc"])
def test_check_build_refuses_float_and_libc(tmp_path: Path, case: str) -> None:
    body = {"clean": "int f(int x) { return x * 3; }",
            "float": "float f(float x) { return x * 3.0f; }",          # soft-float call on M3
            "fpu": "double f(double x) { return x * 3.0; }",           # VFP on the M4 build
            "libc": "#include <stdlib.h>\nint f(int x) { return abs(x) + rand(); }"}[case]
    (tmp_path / "x.c").write_text(body + "\nint main(void) { return (int)f(2); }\n")
    cpu = (["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
           if case == "fpu" else ["-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"])
    obj, lib, elf = tmp_path / "x.o", tmp_path / "libx.a", tmp_path / "x.elf"
    subprocess.run(["arm-none-eabi-gcc", *cpu, "-O2", "-c", str(tmp_path / "x.c"), "-o", str(obj)],
                   check=True, timeout=60)
    subprocess.run(["arm-none-eabi-ar", "rcs", str(lib), str(obj)], check=True, timeout=60)
    subprocess.run(["arm-none-eabi-gcc", *cpu, "--specs=nosys.specs", f"-Wl,-Map={elf}.map",
                    str(obj), "-o", str(elf)], check=True, timeout=60, capture_output=True)
    r = subprocess.run(["sh", str(ROOT / "engine_c" / "cortex_m" / "check_build.sh"), str(lib),
                        "--", str(elf)], capture_output=True, text=True, timeout=60)
    if case == "clean":
        assert r.returncode == 0, r.stderr
    else:
        assert r.returncode == 1
        assert {"float": "soft-float", "fpu": "floating-point instructions",
                "libc": "outside memset/memcpy"}[case] in r.stderr
