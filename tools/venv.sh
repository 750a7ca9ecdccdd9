#!/usr/bin/env bash
# Makes (or refreshes) the project's Python venv at .venv from the pinned
# tools/requirements.txt: fmpy, libcosimpy, numpy, scipy, pytest for the tests, and the
# ziglang + cargo-zigbuild pair that links the cross-platform FMU binaries.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ] || ! cmp -s tools/requirements.txt .venv/.requirements 2>/dev/null; then
    python3 -m venv .venv
    .venv/bin/pip install --quiet --disable-pip-version-check -r tools/requirements.txt
    cp tools/requirements.txt .venv/.requirements
fi
