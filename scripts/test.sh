#!/usr/bin/env bash
# The whole test suite: install what is missing, build with warnings as errors, run ctest. The
# suite includes the repository checks (clang-format, include layering, configure matrix) and a
# second build with clang (A3P_CLANG_CHECK=OFF in the environment skips it) and the container
# test (scripts/container-test.sh; A3P_CONTAINER_CHECK=OFF skips it).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh -DA3P_WERROR=ON -DA3P_BUILD_TESTS=ON -DA3P_CHECKS=ON \
  -DA3P_CLANG_CHECK="${A3P_CLANG_CHECK:-ON}" -DA3P_CONTAINER_CHECK="${A3P_CONTAINER_CHECK:-ON}"
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 1200
