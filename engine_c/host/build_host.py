"""cffi build of ``engine_c._host``: the host-side float quantiser (quantize.c) that
lets ``Engine.step`` cost one C call. Not part of the engine core (it uses doubles).
Build in place from the repo root: ``.venv/bin/python engine_c/host/build_host.py``.
Without it, ``Engine`` falls back to the (slower) numpy quantiser with the same rule."""

from __future__ import annotations

import os
from pathlib import Path

from cffi import FFI

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parent.parent

CDEF = """
void mirosot_host_quantize(const double *ball, const double *ours, const double *theirs,
                           int32_t game_state, uint32_t frame, int32_t *words);
"""

ffibuilder = FFI()
ffibuilder.cdef(CDEF)
ffibuilder.set_source(
    "engine_c._host",
    "#include <stdint.h>\n" + CDEF,
    sources=[str((HERE / "quantize.c").relative_to(REPO_ROOT))],
    extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra"],
    libraries=["m"],
)


def build() -> None:
    cwd = os.getcwd()
    os.chdir(REPO_ROOT)  # the source path is relative to the repo root
    try:
        ffibuilder.compile(tmpdir=str(REPO_ROOT), verbose=False)
    finally:
        os.chdir(cwd)


if __name__ == "__main__":
    build()
