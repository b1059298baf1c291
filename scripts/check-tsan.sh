#!/usr/bin/env bash
# ThreadSanitizer over the daemon's concurrency: a clang -fsanitize=thread build of a3pd and of
# the service's in-process tests in build-tsan/; then the main build's daemon tests that race
# writers, deletes, imports, connections and stops, run against that a3pd (A3P_DAEMON). The
# test clients stay uninstrumented: they share nothing with the daemon but sockets. A race in the
# daemon stops it with exit status 66, which fails the test that stops it.
set -euo pipefail
cd "$(dirname "$0")/.."
cxx=$(command -v clang++-14 || command -v clang++)
CXX="$cxx" cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DA3P_WERROR=ON \
  -DA3P_BUILD_TESTS=ON -DA3P_BUILD_BENCH=OFF -DA3P_CHECKS=OFF -DA3P_SANITIZE=thread >/dev/null
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! cmake --build build-tsan -j"$(nproc)" --target a3pd server_test >"$log" 2>&1; then
  grep -v '^\[' "$log" >&2
  echo "tsan build failed" >&2
  exit 1
fi
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1 suppressions=$PWD/tests/tsan.supp"
build-tsan/tests/server_test --gtest_filter='ServiceTest.*' --gtest_brief=1
[ -x build/tests/daemon_test ] || cmake --build build --target daemon_test >/dev/null
A3P_SANITIZED=1 A3P_DAEMON="$PWD/build-tsan/bin/a3pd" build/tests/daemon_test --gtest_brief=1 \
  --gtest_filter='RaceTest.*:DurabilityTest.*:TransportTest.AFullPool*:TransportTest.AtTheConnectionCap*:TransportTest.TenThousand*:AuthTest.ARevoked*:BoundedWorkTest.Sigterm*:ImportTest.ALarge*:PostgresFaultTest.*:ClusterNodesTest.*'
echo "no data race found"
