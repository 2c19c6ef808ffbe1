"""The plain C build: `make -C engine_c check` (static library + example program on the
committed sample frames) gives the same commands as the Python wrapper, the core builds
with -Wconversion -Werror, and it uses no floating point."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ENGINE_DIR = Path(__file__).resolve().parent.parent / "engine_c"
HAVE_TOOLS = shutil.which("make") is not None and shutil.which("gcc") is not None
needs_tools = pytest.mark.skipif(not HAVE_TOOLS, reason="make and gcc are needed")


@needs_tools
def test_make_check_builds_and_matches_expected(tmp_path: Path) -> None:
    build = tmp_path / "build"
    r = subprocess.run(["make", "-C", str(ENGINE_DIR), "check", f"BUILD={build}"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (build / "libmirosot.a").exists()
    assert "make check: OK" in r.stdout


def test_expected_output_is_the_wrappers_answer() -> None:
    """The committed expected file is what engine_c.Engine answers today (so make check
    compares the C build against the cffi build, not against a stale file)."""
    sys.path.insert(0, str(ENGINE_DIR / "examples"))
    try:
        import make_sample
    finally:
        sys.path.pop(0)
    got = make_sample.expected_lines(ENGINE_DIR / "examples" / "sample_frames.txt")
    assert got == (ENGINE_DIR / "examples" / "sample_frames.expected").read_text().splitlines()


@needs_tools
@pytest.mark.parametrize("source", sorted(p.name for p in (ENGINE_DIR / "csrc").glob("*.c")))
def test_core_file_has_no_floating_point(source: str, tmp_path: Path) -> None:
    """-mgeneral-regs-only makes gcc refuse any floating-point operation."""
    r = subprocess.run(
        ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Wconversion", "-Werror",
         "-mgeneral-regs-only", "-iquote", str(ENGINE_DIR / "csrc"), "-c",
         str(ENGINE_DIR / "csrc" / source), "-o", str(tmp_path / "x.o")],
        capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
