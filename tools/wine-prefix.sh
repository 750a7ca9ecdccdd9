#!/usr/bin/env bash
# Makes the Wine prefix the win64 tests run in (default target/wine-prefix), once:
# a 64-bit prefix, plus the test-only stand-in bcryptprimitives.dll (tests/wine/) that
# Debian 12's Wine 8.0 lacks and Rust's standard library on Windows needs. The stand-in is
# built with the venv's zig and never goes into an FMU. Prints the prefix.
set -euo pipefail
cd "$(dirname "$0")/.."
prefix=$(realpath -m "${1:-target/wine-prefix}")
export WINEPREFIX="$prefix" WINEDEBUG=-all WINEDLLOVERRIDES="mscoree=;mshtml="
dll="$prefix/drive_c/windows/system32/bcryptprimitives.dll"
if [ ! -f "$prefix/system.reg" ]; then
    mkdir -p "$prefix"
    wineboot -i >/dev/null 2>&1 || true
    wineserver -w
    [ -f "$prefix/system.reg" ] || { echo "wine-prefix: wineboot did not create $prefix" >&2; exit 1; }
fi
if [ ! -f "$dll" ] || [ tests/wine/bcryptprimitives.c -nt "$dll" ]; then
    .venv/bin/python -m ziglang cc -target x86_64-windows-gnu -shared -O2 \
        -o "$dll" tests/wine/bcryptprimitives.c -lbcrypt
fi
echo "$prefix"
