#!/usr/bin/env bash
# Builds everything (tests, bench and the libFuzzer harnesses) with clang, AddressSanitizer and
# UndefinedBehaviorSanitizer, warnings as errors, in build-clang/: the code must compile with
# both of Debian's compilers (gcc 12 and clang 14), and scripts/check-sanitized.sh then runs the
# suite and the fuzzers from this build. Every file is compiled alone here (A3P_UNITY=OFF),
# which checks that each includes what it uses.
set -euo pipefail
cd "$(dirname "$0")/.."
cxx=$(command -v clang++-14 || command -v clang++)
# RelWithDebInfo: sanitized code at -O0 would make the timed suite several times slower.
CXX="$cxx" cmake -S . -B build-clang -DCMAKE_BUILD_TYPE=RelWithDebInfo -DA3P_WERROR=ON \
  -DA3P_BUILD_TESTS=ON -DA3P_BUILD_BENCH=ON -DA3P_CHECKS=OFF -DA3P_UNITY=OFF \
  -DA3P_SANITIZE=address,undefined -DA3P_FUZZ=ON >/dev/null
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! cmake --build build-clang -j"$(nproc)" >"$log" 2>&1; then
  grep -v '^\[' "$log" >&2  # the diagnostics, without the progress lines
  echo "clang build failed" >&2
  exit 1
fi
echo "clang build clean (ASan + UBSan)"
