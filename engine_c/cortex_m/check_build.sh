#!/bin/sh
# Checks of a Cortex-M cross build (make -C engine_c cortex-m runs it):
#   check_build.sh LIB.a ... -- PROGRAM.elf ...
# LIB.a: every symbol the libraries use but do not define is a memset/memcpy-class
#   function or a libgcc integer helper (64-bit division and shifts), and no object holds
#   a floating-point (VFP) instruction;
# PROGRAM.elf: neither its link map (PROGRAM.elf.map) nor its symbol table names a
#   soft-float routine (__aeabi_f*, __aeabi_d*, __aeabi_[u]i2f/l2d..., __addsf3, ...).
set -eu
NM="${CROSS:-arm-none-eabi-}nm"
OBJDUMP="${CROSS:-arm-none-eabi-}objdump"
ALLOWED='^(memset|memcpy|memmove|memcmp|__aeabi_mem(cpy|move|set|clr)[48]?|__aeabi_u?ldivmod|__aeabi_u?idiv(mod)?|__aeabi_ll(sl|sr)|__aeabi_lasr|__aeabi_lmul|__aeabi_u?lcmp)$'
SOFTFLOAT='__aeabi_[fd][a-z0-9_]+|__aeabi_u?[il]2[fd]|__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|unord|extend|trunc|fix|fixuns|float|floatun)[a-z]*[sdt]f[0-9]?'
libs=""
while [ $# -gt 0 ] && [ "$1" != "--" ]; do libs="$libs $1"; shift; done
[ $# -gt 0 ] && shift
status=0
if [ -n "$libs" ]; then
    defined=$($NM --defined-only $libs 2>/dev/null | awk 'NF == 3 { print $3 }' | sort -u)
    used=$($NM -u $libs 2>/dev/null | awk 'NF == 2 { print $2 }' | sort -u)
    external=$(printf '%s\n' "$used" | grep -vxF -e "$defined" -e '' || true)
    bad=$(printf '%s\n' "$external" | grep -vE "$ALLOWED" | grep -v '^$' || true)
    if [ -n "$bad" ]; then
        echo "check_build: the libraries call outside memset/memcpy-class and integer helpers:" $bad >&2
        status=1
    fi
    fpu=$($OBJDUMP -d $libs | grep -E '^ +[0-9a-f]+:.*	v[a-z]+(\.[a-z0-9]+)*	' | head -5 || true)
    if [ -n "$fpu" ]; then
        echo "check_build: floating-point instructions in the libraries:" >&2
        echo "$fpu" >&2
        status=1
    fi
    echo "check_build:$libs: external calls:" $(printf '%s\n' "$external" | tr '\n' ' ')
fi
for elf in "$@"; do
    hits=$( { grep -oE "$SOFTFLOAT" "$elf.map" || true; $NM "$elf" | grep -oE "$SOFTFLOAT" || true; } | sort -u)
    if [ -n "$hits" ]; then
        echo "check_build: $elf links soft-float routines:" $hits >&2
        status=1
    else
        echo "check_build: $elf: no soft-float routine in the map or the symbols"
    fi
done
exit $status
