#!/usr/bin/env bash
# The Python wheels that need no Rust where they are installed (README, "From Python"):
# target/wheels/csifoc-<version>-cp311-abi3-manylinux_2_17_x86_64.whl — the extension
# module linked by zig against glibc 2.17 (manylinux2014), the shipped scenarios compiled
# in, and the FMUs of target/fmu (run `cargo run --release -- build --platforms all` first
# for the linux64 + win64 archives; tools/test.sh does) in csifoc/fmus/ — and
# csifoc-<version>-cp311-abi3-win_amd64.whl, the same for 64-bit Windows: cross-linked by
# zig against python3.dll (PyO3 makes the import library; rustc needs mingw's dlltool for
# the Windows imports of getrandom).
# Needs the venv and the Debian packages of tools/install-toolchains.sh (maturin, ziglang,
# binutils-mingw-w64-x86-64).
set -euo pipefail
cd "$(dirname "$0")/.."

fmus=(target/fmu/CsiFocController.fmu target/fmu/CsiPmsmPlant.fmu)
for f in "${fmus[@]}"; do
    [ -f "$f" ] || { echo "tools/wheel.sh: $f is missing: run \`cargo run --release -- build --platforms all\` first" >&2; exit 1; }
done
stage=python/csifoc/fmus
# the FMUs are in the package only while the wheel is built: a checkout's package (maturin
# develop) takes them from target/fmu, where the build puts them
trap 'rm -rf "$stage"' EXIT
rm -rf "$stage" && mkdir -p "$stage" && cp "${fmus[@]}" "$stage/"
rm -f target/wheels/csifoc-*.whl
(cd python && SOURCE_DATE_EPOCH=315532800 CARGO_TARGET_DIR="$PWD/../target" PATH="$PWD/../.venv/bin:$PATH" \
    ../.venv/bin/maturin build --release --quiet --zig --compatibility manylinux2014 --out ../target/wheels)
(cd python && SOURCE_DATE_EPOCH=315532800 CARGO_TARGET_DIR="$PWD/../target" PATH="$PWD/../.venv/bin:$PATH" \
    ../.venv/bin/maturin build --release --quiet --zig --target x86_64-pc-windows-gnu --interpreter python3.11 \
    --features pyo3/generate-import-lib --out ../target/wheels)
ls target/wheels/csifoc-*.whl
