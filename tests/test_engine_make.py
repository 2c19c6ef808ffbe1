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


@pytest.mark.skipif(not HAVE_TOOLS or shutil.which("nm") is None, reason="make, gcc, nm needed")
def test_engine_objects_hold_no_malloc_and_no_global_data(tmp_path: Path) -> None:
    """nm over the static library the Makefile builds: every symbol an object needs is
    defined by another object of the engine (no malloc / free / stdio / libm / libc call at
    all), and no object holds writable data (nm types D/d data, B/b bss, C common, G/g
    small data, S/s): the only data is read-only constant tables (R/r). Tried against a
    probe object with a global counter and a malloc call, which the same check refuses."""
    build = tmp_path / "build"
    r = subprocess.run(["make", "-C", str(ENGINE_DIR), f"BUILD={build}",
                        str(build / "libmirosot.a")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr

    def symbols(path: Path) -> tuple[set[str], set[str], list[str]]:
        out = subprocess.run(["nm", str(path)], capture_output=True, text=True, check=True).stdout
        undefined, defined, writable = set(), set(), []
        for line in out.splitlines():
            parts = line.split()
            if len(parts) == 2 and parts[0] == "U":
                undefined.add(parts[1])
            elif len(parts) == 3:
                defined.add(parts[2])
                if parts[1] in "DdBbCGgSs":
                    writable.append(f"{parts[2]} ({parts[1]})")
        return undefined, defined, writable

    undefined, defined, writable = symbols(build / "libmirosot.a")
    assert undefined - defined == set(), "calls outside the engine"
    assert writable == [], "writable (global or static) data"
    assert {"mirosot_engine_step", "mirosot_tables_load", "mirosot_tables_check_skills"} <= defined

    probe = tmp_path / "probe.c"
    probe.write_text("#include <stdlib.h>\nint counter;\n"
                     "void *probe(void) { counter++; return malloc(4); }\n")
    subprocess.run(["gcc", "-std=c99", "-O2", "-c", str(probe), "-o", str(tmp_path / "probe.o")],
                   check=True, timeout=60)
    u, d, w = symbols(tmp_path / "probe.o")
    assert "malloc" in u - d and w in (["counter (B)"], ["counter (C)"])
