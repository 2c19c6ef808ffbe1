#!/usr/bin/env bash
# The engine and the robot-side radio decoder on emulated Cortex-M targets (docs/embedded.md):
#   1. install the Debian packages where missing (gcc-arm-none-eabi, libnewlib-arm-none-eabi,
#      qemu-system-arm); where they cannot be installed, say so and skip (exit 0);
#   2. golden vectors and the x86 results (tests/cortex_m/make_vectors.py, ~10 s);
#   3. make -C engine_c cortex-m (cross builds + checks) and the QEMU test programs;
#   4. run them on mps2-an385 (Cortex-M3) and mps2-an386 (Cortex-M4) under -icount shift=0,
#      side by side, each comparing its results with the x86 CRCs compiled in; compare.py
#      then compares every result word and names the first difference; cost.py sums up.
# Usage (from anywhere): engine_c/cortex_m/run.sh [--json OUT.json]   PYTHON=... to pick the
# interpreter (default: the repo's .venv). Exit status 0 only when both targets match.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
PY=${PYTHON:-$ROOT/.venv/bin/python}
BUILD=$ROOT/engine_c/build/cortex_m
VEC=$BUILD/vec
JSON_ARGS=()
if [ "${1:-}" = "--json" ]; then JSON_ARGS=(--json "$2"); fi

missing=()
command -v arm-none-eabi-gcc >/dev/null || missing+=(gcc-arm-none-eabi)
# newlib provides memcpy/memset for the links; the compiler alone answers a bare name
if ! command -v arm-none-eabi-gcc >/dev/null ||
   [ "$(arm-none-eabi-gcc -print-file-name=libc.a)" = "libc.a" ]; then
    missing+=(libnewlib-arm-none-eabi)
fi
command -v qemu-system-arm >/dev/null || missing+=(qemu-system-arm)
if [ ${#missing[@]} -gt 0 ]; then
    echo "cortex-m: missing ${missing[*]}: installing them with apt-get"
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null &&
       { apt-get install -y -q "${missing[@]}" >/dev/null 2>&1 ||
         { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q "${missing[@]}" >/dev/null 2>&1; }; }; then
        echo "cortex-m: installed ${missing[*]}"
    else
        echo "cortex-m: SKIPPED: cannot install ${missing[*]} (needs root and apt-get with a" \
             "Debian mirror); nothing was built or run on the emulated targets"
        exit 0
    fi
fi

echo "== golden vectors from the x86 engine and decoder =="
"$PY" tests/cortex_m/make_vectors.py "$VEC"
echo "== cross builds (make -C engine_c cortex-m) and the test programs =="
make -s -j2 -C engine_c cortex-m
make -s -C engine_c/cortex_m harness VEC="$VEC"

status=0
TARGETS="m3:mps2-an385 m4:mps2-an386"
for target in $TARGETS; do  # both cores at once (two CPUs), each with its own log
    core=${target%%:*} board=${target#*:}
    rm -f "$BUILD/$core-O2"/{cortex_m_out.bin,cortex_m_cost.bin,qemu.log,qemu.status}
    # semihosting files open in QEMU's working directory: the core's build directory
    (cd "$BUILD/$core-O2"; rc=0
     timeout 120 qemu-system-arm -M "$board" -nographic -monitor none -serial none \
        -semihosting-config enable=on,target=native -icount shift=0,align=off,sleep=off \
        -kernel harness.elf > qemu.log 2>&1 || rc=$?
     echo $rc > qemu.status) &
done
wait
for target in $TARGETS; do
    core=${target%%:*} board=${target#*:}
    echo "== $core on QEMU $board =="
    cat "$BUILD/$core-O2/qemu.log"
    if [ "$(cat "$BUILD/$core-O2/qemu.status")" != 0 ]; then
        echo "cortex-m: the $core test program failed (exit status $(cat "$BUILD/$core-O2/qemu.status"))"
        status=1
    fi
    "$PY" tests/cortex_m/compare.py "$VEC" "$BUILD/$core-O2/cortex_m_out.bin" "$core" || status=1
done
[ $status = 0 ] && "$PY" tests/cortex_m/cost.py "$VEC" "$BUILD" "${JSON_ARGS[@]}"
exit $status
