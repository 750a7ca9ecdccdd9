#!/usr/bin/env bash
# Installs the Debian packages named as arguments that are not installed yet (apt-get,
# needs root; without root it names them and the command to run, and fails). Used by
# tools/install-toolchains.sh and tools/test-importers.sh.
set -euo pipefail
need=()
for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
    if [ "$(id -u)" != 0 ]; then
        echo "apt-install: these Debian packages are missing and installing them needs root: ${need[*]}" >&2
        echo "  run: sudo apt-get update && sudo apt-get install -y ${need[*]}" >&2
        exit 1
    fi
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${need[@]}"
fi
