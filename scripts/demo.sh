#!/usr/bin/env bash
# The main job: install what is missing, build, and reproduce the paper's corridor experiment
# (both learning profiles, 10 seeds), printing what was learned and writing figures to
# out/reproduction/. Arguments go to bench/reproduce (try --episodes 100000 for a quick run).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
exec build/bin/reproduce --out out/reproduction "$@"
