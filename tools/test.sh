#!/usr/bin/env bash
# The one command that runs every test (README: "Run all tests"; .ci/run calls it).
# Installs what it needs: the Rust toolchain is the machine's; Python packages go into a
# venv at .venv from the pinned tools/requirements.txt.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s\n' "$*"; }

step "format and lints"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --release -- -D warnings

step "build the FMUs (target/fmu/)"
cargo run --release --quiet -- build

step "golden modelDescriptions"
cargo run --release --quiet -- model-descriptions --check

step "Rust tests (unit, FMI conformance through libloading, closed loop)"
cargo test --workspace --release

step "Python venv (tools/requirements.txt)"
if [ ! -x .venv/bin/python ] || ! cmp -s tools/requirements.txt .venv/.requirements 2>/dev/null; then
    python3 -m venv .venv
    .venv/bin/pip install --quiet --disable-pip-version-check -r tools/requirements.txt
    cp tools/requirements.txt .venv/.requirements
fi

step "Python tests (fmpy, libcosimpy, reference plant)"
.venv/bin/python -m pytest -q tests/python
