#!/usr/bin/env bash
# The one command that runs every test (README: "Run all tests"; .ci/run calls it).
# Installs what it needs first (tools/install-toolchains.sh): the Rust cross targets, the
# Python venv at .venv from the pinned tools/requirements.txt (fmpy, libcosimpy, ziglang,
# cargo-zigbuild, ...), and Debian's wine, qemu-user and aarch64 C library.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s\n' "$*"; }

step "toolchains (rustup targets, .venv, wine, qemu-user)"
bash tools/install-toolchains.sh

step "format and lints"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --release -- -D warnings

step "build the FMUs for every platform (target/fmu/, target/fmu/linux-aarch64/)"
cargo run --release --quiet -- build --platforms all

step "the host build that \`cargo run --release -- run\` makes on a machine with only Rust"
cargo run --release --quiet -- build --platforms host --out target/fmu-host

step "golden modelDescriptions"
cargo run --release --quiet -- model-descriptions --check

step "cross-build the master for Windows and aarch64 Linux, and the Wine prefix"
PATH="$PWD/.venv/bin:$PATH" cargo zigbuild --release --quiet --bin csifoc \
    --target x86_64-pc-windows-gnu --target aarch64-unknown-linux-gnu.2.17
bash tools/wine-prefix.sh target/wine-prefix

step "Rust tests (unit, FMI conformance on the linux64 binaries, closed loop, master, platforms under wine and qemu)"
cargo test --workspace --release

step "the Python package csifoc (python/, maturin develop into .venv)"
(cd python && CARGO_TARGET_DIR="$PWD/../target" ../.venv/bin/maturin develop --release --quiet)

step "the release folder target/dist/ (FMUs, SSP packages, the wheel that needs no Rust, tools/dist.sh)"
bash tools/dist.sh

step "Python tests (fmpy, libcosimpy, ecos, FMU Manipulation Toolbox, the csifoc package and its wheel, SSP packages, reference plant)"
.venv/bin/python -m pytest -q tests/python
