#!/usr/bin/env bash
# The release folder for a partner (docs/exchange.md): one command writes target/dist/ —
#   fmu/                 CsiFocController.fmu, CsiPmsmPlant.fmu (linux64 + win64)
#   fmu/linux-aarch64/   the same for aarch64 Linux
#   ssp/<scenario>.ssp   an SSP 1.0 system package per shipped scenario
#   wheel/               the Python wheels that need no Rust (manylinux2014 x86_64, win_amd64)
#   README.md            for the receiver: which file to load in which tool (tools/dist-README.md)
#   SHA256SUMS           of every file above (`sha256sum -c SHA256SUMS` in target/dist/)
# Installs what it needs first (tools/install-toolchains.sh), like the test command.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/install-toolchains.sh
cargo run --release --quiet -- build --platforms all
bash tools/wheel.sh

dist=target/dist
rm -rf "$dist" && mkdir -p "$dist/fmu/linux-aarch64" "$dist/ssp" "$dist/wheel"
cp target/fmu/CsiFocController.fmu target/fmu/CsiPmsmPlant.fmu "$dist/fmu/"
cp target/fmu/linux-aarch64/CsiFocController.fmu target/fmu/linux-aarch64/CsiPmsmPlant.fmu "$dist/fmu/linux-aarch64/"
cargo run --release --quiet -- ssp --fmu-dir target/fmu --out "$dist/ssp"
cp target/wheels/csifoc-*.whl "$dist/wheel/"
version=$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -1)
sed "s/@VERSION@/$version/g" tools/dist-README.md > "$dist/README.md"
(cd "$dist" && find . -type f ! -name SHA256SUMS | sed 's|^\./||' | LC_ALL=C sort | xargs sha256sum > SHA256SUMS)
echo "wrote $dist:"
(cd "$dist" && LC_ALL=C find . -type f | LC_ALL=C sort)
