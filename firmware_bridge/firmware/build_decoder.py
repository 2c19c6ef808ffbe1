"""cffi (API mode) build of the robot-side radio decoder, for host tests.

Run from the repository root to build in place:
    .venv/bin/python firmware_bridge/firmware/build_decoder.py
``setup.py`` also lists this file in ``cffi_modules`` so ``pip install -e .`` builds it.
The cdef is the header's region between ``/* cdef-begin */`` and ``/* cdef-end */``,
so the header stays the one description of the interface.
"""

from __future__ import annotations

from pathlib import Path

from cffi import FFI

HERE = Path(__file__).resolve().parent
HEADER = HERE / "radio_decoder.h"
SOURCE = HERE / "radio_decoder.c"
REPO_ROOT = HERE.parent.parent


def cdef_region(header_text: str) -> str:
    """The part of the header between the cdef markers; ValueError if a marker is missing."""
    begin, end = "/* cdef-begin */", "/* cdef-end */"
    start = header_text.find(begin)
    stop = header_text.find(end)
    if start < 0 or stop < start:
        raise ValueError(f"{HEADER.name} lacks the {begin} ... {end} markers")
    return header_text[start + len(begin) : stop]


ffibuilder = FFI()
ffibuilder.cdef(cdef_region(HEADER.read_text()))
ffibuilder.set_source(
    "firmware_bridge.firmware._decoder",
    '#include "radio_decoder.h"',
    # Paths relative to the repo root, where setuptools runs cffi_modules.
    sources=[str(SOURCE.relative_to(REPO_ROOT))],
    include_dirs=[str(HERE.relative_to(REPO_ROOT))],
    # Warnings on, but no -Werror: cffi's generated glue is not ours to fix. The
    # decoder's own file is held to -Werror by tests/test_firmware_decoder.py.
    extra_compile_args=["-std=c99", "-Wall", "-Wextra"],
)

if __name__ == "__main__":
    import os

    os.chdir(REPO_ROOT)
    ffibuilder.compile(tmpdir=str(REPO_ROOT), verbose=True)
