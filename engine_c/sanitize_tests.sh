#!/bin/sh
# Build engine_c._engine_asan (AddressSanitizer + UndefinedBehaviorSanitizer)
# and run the given pytest files against it.
# Usage (repo root): engine_c/sanitize_tests.sh tests/test_engine_fixed.py ...
set -eu
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
MIROSOT_SANITIZE=1 "$PY" engine_c/build_engine.py > /dev/null
# A stock Python is not built with ASan: the runtime must be preloaded, and
# the interpreter's own allocations are not leak-checked.
LIBASAN=$(gcc -print-file-name=libasan.so)
LIBUBSAN=$(gcc -print-file-name=libubsan.so)
export LD_PRELOAD="$LIBASAN $LIBUBSAN"
export ASAN_OPTIONS=detect_leaks=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
export MIROSOT_ENGINE_MODULE=engine_c._engine_asan
exec "$PY" -m pytest -q -p no:cacheprovider "$@"
