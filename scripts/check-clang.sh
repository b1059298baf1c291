#!/usr/bin/env bash
# Builds everything (tests and bench included) with clang, warnings as errors, in build-clang/:
# the code must compile with both of Debian's compilers (gcc 12 and clang 14). Tests run once,
# in the gcc build. Every file is compiled alone here (A3P_UNITY=OFF), which checks that each
# includes what it uses.
set -euo pipefail
cd "$(dirname "$0")/.."
cxx=$(command -v clang++-14 || command -v clang++)
CXX="$cxx" cmake -S . -B build-clang -DCMAKE_BUILD_TYPE=Debug -DA3P_WERROR=ON \
  -DA3P_BUILD_TESTS=ON -DA3P_BUILD_BENCH=ON -DA3P_CHECKS=OFF -DA3P_UNITY=OFF >/dev/null
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! cmake --build build-clang -j"$(nproc)" >"$log" 2>&1; then
  grep -v '^\[' "$log" >&2  # the diagnostics, without the progress lines
  echo "clang build failed" >&2
  exit 1
fi
echo "clang build clean"
