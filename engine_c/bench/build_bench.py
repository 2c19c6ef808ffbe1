"""cffi build of ``engine_c._bench``: the benchmark timing loops (bench_loop.c, which has
a clock and floating point, so it stays out of the engine core) linked with a copy of
the core sources. Built on first use by ``mirosot bench engine``, or in place with
``.venv/bin/python engine_c/bench/build_bench.py`` from the repo root."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from cffi import FFI

HERE = Path(__file__).resolve().parent
CSRC = HERE.parent / "csrc"
REPO_ROOT = HERE.parent.parent

BENCH_CDEF = """
double bench_clock_overhead_ns(int reps);
void bench_noop(void);
int bench_step(const mirosot_tables_t *t, engine_t *e, const mirosot_frame_t *frames,
               int n_frames, int reps, int64_t *out_ns);
int32_t bench_fis(const mirosot_tables_t *t, const q16_t *s, int n_states, int samples,
                  int inner, int64_t *out_ns);
double naive_fis_double(const double *s, const double *a, const double *b, const double *c,
                        const double *cons);
int bench_naive(const double *s, int n_states, const double *a, const double *b,
                const double *c, const double *cons, int samples, int inner, int64_t *out_ns,
                double *sink);
"""


def make_builder() -> FFI:
    sys.path.insert(0, str(HERE.parent))
    try:
        from build_engine import HEADERS, cdef_region
    finally:
        sys.path.pop(0)
    builder = FFI()
    builder.cdef("\n".join(cdef_region(h) for h in HEADERS) + BENCH_CDEF)
    sources = sorted(str(p.relative_to(REPO_ROOT)) for p in CSRC.glob("*.c"))
    sources.append(str((HERE / "bench_loop.c").relative_to(REPO_ROOT)))
    builder.set_source(
        "engine_c._bench",
        "".join(f'#include "{h}"\n' for h in HEADERS) + BENCH_CDEF,
        sources=sources,
        # -iquote, not -I: csrc/features.h must not shadow glibc's <features.h>
        extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-iquote", str(CSRC)],
        libraries=["m"],
    )
    return builder


ffibuilder = make_builder()


def build() -> None:
    cwd = os.getcwd()
    os.chdir(REPO_ROOT)  # sources are relative to the repo root
    try:
        ffibuilder.compile(tmpdir=str(REPO_ROOT), verbose=False)
    finally:
        os.chdir(cwd)


if __name__ == "__main__":
    build()
