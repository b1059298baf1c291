#!/usr/bin/env bash
# The whole test suite: install what is missing, build with warnings as errors, run ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh -DA3P_WERROR=ON -DA3P_BUILD_TESTS=ON
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 1200
