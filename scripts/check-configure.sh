#!/usr/bin/env bash
# Every combination of A3P_BUILD_TESTS and A3P_BUILD_BENCH configures (the full builds: .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for tests in ON OFF; do
  for bench in ON OFF; do
    if ! cmake -S . -B "$tmp/$tests-$bench" -DA3P_BUILD_TESTS=$tests -DA3P_BUILD_BENCH=$bench \
        >"$tmp/log" 2>&1; then
      echo "A3P_BUILD_TESTS=$tests A3P_BUILD_BENCH=$bench does not configure:" >&2
      cat "$tmp/log" >&2
      exit 1
    fi
    echo "A3P_BUILD_TESTS=$tests A3P_BUILD_BENCH=$bench configures"
  done
done
