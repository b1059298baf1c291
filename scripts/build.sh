#!/usr/bin/env bash
# Configures and builds a3p in build/ (binaries in build/bin/). Extra arguments go to cmake;
# A3P_TARGETS="a b" builds only those targets (the demo does not need the tests).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
targets=()
for t in ${A3P_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build build -j"$(nproc)" "${targets[@]}"
