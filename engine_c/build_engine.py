"""cffi (API mode) build of the C engine as ``engine_c._engine``.

The cdef is assembled from the headers in HEADERS (dependency order): each
header holds one region between ``/* cdef-begin */`` and ``/* cdef-end */``
with only what cffi's cdef parses. Every ``csrc/*.c`` is compiled.

``MIROSOT_SANITIZE=1`` builds ``engine_c._engine_asan`` instead, with
AddressSanitizer + UndefinedBehaviorSanitizer (see sanitize_tests.sh).

Build in place from the repo root: ``.venv/bin/python engine_c/build_engine.py``.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from cffi import FFI

CSRC = Path(__file__).resolve().parent / "csrc"
REPO_ROOT = CSRC.parent.parent

# Dependency order; later parts of the engine append their headers here.
HEADERS: list[str] = ["fixed.h", "crc32.h", "tables.h", "fis.h", "pnn.h"]
HEADERS += ["frame.h", "geom.h", "ballfilter.h", "features.h", "motion.h", "skills.h", "roles.h",
            "policy.h", "keeper.h", "setplay.h", "engine.h", "batch.h"]

_REGION = re.compile(r"/\* cdef-begin \*/\n(.*?)/\* cdef-end \*/", re.DOTALL)
# -fno-wrapv: Python's own CFLAGS (sysconfig) carry -fwrapv, which makes signed overflow
# defined and so invisible to UBSan; the sanitizer build must see it.
SANITIZE_FLAGS = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer",
                  "-fno-sanitize-recover=all", "-fno-wrapv"]


def cdef_region(header: str) -> str:
    """The text between the cdef markers of one header (exactly one region)."""
    text = (CSRC / header).read_text()
    regions = _REGION.findall(text)
    if len(regions) != 1:
        raise ValueError(f"{header}: expected one cdef-begin/cdef-end region, found {len(regions)}")
    return regions[0]


def sources_sha256(csrc: Path = CSRC) -> str:
    """sha256 over every csrc/*.c and *.h (name, NUL, bytes; sorted by name): the
    identity of the engine sources a build was made from."""
    digest = hashlib.sha256()
    for entry in sorted(csrc.iterdir(), key=lambda e: e.name):
        if entry.name.endswith((".c", ".h")):
            digest.update(entry.name.encode() + b"\0" + entry.read_bytes())
    return digest.hexdigest()


# Outside the engine core (csrc has no strings or I/O): the wrapper module answers
# which sources it was compiled from, so a match log names the library that ran, not
# whatever sources sit on disk next to it.
_BUILD_ID_CDEF = "const char *mirosot_build_sources_sha256(void);"
_BUILD_ID_SOURCE = ('const char *mirosot_build_sources_sha256(void) {{ return "{sha}"; }}\n')


def make_builder(sanitize: bool) -> FFI:
    builder = FFI()
    builder.cdef("\n".join(cdef_region(h) for h in HEADERS) + "\n" + _BUILD_ID_CDEF)
    sources = sorted(str(p.relative_to(REPO_ROOT)) for p in CSRC.glob("*.c"))
    includes = "".join(f'#include "{h}"\n' for h in HEADERS)
    includes += _BUILD_ID_SOURCE.format(sha=sources_sha256())
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra"]
    module = "engine_c._engine_asan" if sanitize else "engine_c._engine"
    builder.set_source(
        module,
        includes,
        sources=sources,
        # -iquote, not -I: csrc/features.h must not shadow glibc's <features.h>
        extra_compile_args=flags + ["-iquote", str(CSRC)] + (SANITIZE_FLAGS if sanitize else []),
        extra_link_args=SANITIZE_FLAGS if sanitize else [],
    )
    return builder


ffibuilder = make_builder(os.environ.get("MIROSOT_SANITIZE") == "1")

if __name__ == "__main__":
    os.chdir(REPO_ROOT)  # sources are given relative to the repo root
    ffibuilder.compile(tmpdir=str(REPO_ROOT), verbose=True)
