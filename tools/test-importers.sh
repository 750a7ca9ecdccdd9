#!/usr/bin/env bash
# The importers that take too long to install for the test command: rust-fmi's fmi-sim
# (crates.io; building it takes about 10 to 17 minutes on 2 cores, mostly arrow and its
# bindgen step). Installs what it needs and nothing that is there:
#   - Debian's libclang1-14 and libclang-common-14-dev (bindgen; apt-get, needs root),
#   - the pinned Python venv .venv (tools/venv.sh),
#   - fmi-sim 0.7.0 into target/importers/ (cargo install --locked),
#   - the FMUs for this machine (cargo run --release -- build) when target/fmu lacks them;
# then runs each FMU alone in fmi-sim and in fmpy on the same input table and checks they
# agree within 1e-12 of each output's range (tools/importers/fmi_sim_check.py).
# The other importers (fmpy, OSP libcosim, ecos, FMU Manipulation Toolbox, fmusim, the
# FMI Compliance Checker) run in the test command, tools/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."

FMI_SIM_VERSION=0.7.0
LLVM=/usr/lib/llvm-14

bash tools/apt-install.sh libclang1-14 libclang-common-14-dev

bash tools/venv.sh

root=target/importers
fmi_sim="$root/bin/fmi-sim"
# (fmi-sim prints its version on stderr, with a failing exit status)
version=$( [ -x "$fmi_sim" ] && "$fmi_sim" --version 2>&1 || true )
if ! grep -q "fmi-sim $FMI_SIM_VERSION" <<<"$version"; then
    include=$(ls -d "$LLVM"/lib/clang/*/include | head -n 1)
    echo "test-importers: building fmi-sim $FMI_SIM_VERSION (10 to 17 minutes on 2 cores)"
    LIBCLANG_PATH="$LLVM/lib" BINDGEN_EXTRA_CLANG_ARGS="-I$include" \
        cargo install fmi-sim --version "$FMI_SIM_VERSION" --locked --force --root "$root" --target-dir "$root/build"
fi

if [ ! -f target/fmu/CsiFocController.fmu ] || [ ! -f target/fmu/CsiPmsmPlant.fmu ]; then
    cargo run --release --quiet -- build
fi

.venv/bin/python tools/importers/fmi_sim_check.py "$fmi_sim" target/fmu
