#!/usr/bin/env bash
# Installs what `build --platforms all` and the foreign-platform tests need, and nothing
# when it is already there:
#   - the Rust standard libraries of the cross targets (rustup target add),
#   - ziglang and cargo-zigbuild (pinned, into .venv, through tools/venv.sh),
#   - Debian's wine (runs the win64 binaries), qemu-user (runs the aarch64 ones) and the
#     aarch64 C library that qemu-aarch64 loads them with, and chromium (the headless
#     browser that tests/study_outputs.rs opens report.html in), and mingw's binutils (the
#     dlltool that links the win_amd64 wheel, and objdump that tests read its imports with)
#     (apt-get; needs root).
# `cargo run --release -- run` needs none of this: it builds for the host with plain cargo.
set -euo pipefail
cd "$(dirname "$0")/.."

targets=(x86_64-unknown-linux-gnu x86_64-pc-windows-gnu aarch64-unknown-linux-gnu)
installed=$(rustup target list --installed)
missing=()
for t in "${targets[@]}"; do
    grep -qx "$t" <<<"$installed" || missing+=("$t")
done
if [ ${#missing[@]} -gt 0 ]; then
    rustup target add "${missing[@]}"
fi

bash tools/venv.sh

bash tools/apt-install.sh wine wine64 qemu-user libc6-arm64-cross libgcc-s1-arm64-cross chromium \
    binutils-mingw-w64-x86-64
