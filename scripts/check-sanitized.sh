#!/usr/bin/env bash
# Runs what scripts/check-clang.sh built: `suite` runs the whole test suite under ASan + UBSan
# (any finding fails it: errors abort, leaks fail the daemon's exit); `fuzz NAME SECONDS` runs
# one libFuzzer harness from its seed corpus (tests/fuzz/corpus/NAME, copied: the tree is not
# written) for SECONDS.
set -euo pipefail
cd "$(dirname "$0")/.."
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export A3P_SANITIZED=1  # tests that bound a latency allow for the sanitizers' cost
case "${1:-}" in
  suite)
    cd build-clang
    # The tests that bound a latency run alone afterwards: under sanitizers, beside another
    # test on a 2-core machine, they would measure the neighbour.
    timed='TransportTest.SlowHeaders|TransportTest.TenThousand|RaceTest.ASlowImport|BoundedWorkTest'
    ctest -j"$(nproc)" --timeout 900 --output-on-failure -LE repo -E "$timed" | tail -n 25
    ctest -j1 --timeout 900 --output-on-failure -R "$timed" | tail -n 40
    ;;
  fuzz)
    name=$2
    seconds=${3:-30}
    work=$(mktemp -d)
    trap 'rm -rf "$work"' EXIT
    cp -r "tests/fuzz/corpus/$name" "$work/corpus"
    # A finding is kept in build-clang/fuzz/ (crash-*, leak-*, timeout-*) to replay:
    # build-clang/fuzz/fuzz_NAME FILE.
    "build-clang/fuzz/fuzz_$name" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix=build-clang/fuzz/ -print_final_stats=1 "$work/corpus" 2>&1 | tail -n 12
    ;;
  *)
    echo "usage: $0 suite | fuzz NAME SECONDS" >&2
    exit 2
    ;;
esac
