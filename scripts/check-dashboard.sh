#!/usr/bin/env bash
# The dashboard in a real browser: its TypeScript type-checked (tsc, strict), then
# tests/dashboard/dashboard.mjs drives Debian's chromium (playwright-core, pinned by
# tests/dashboard's lockfile) against this build's a3pd after the corridor simulator ran:
# every figure on the page is compared with the API's, the slider, live updates, a drift event,
# the console. Screenshots go to $A3P_BUILD_DIR/dashboard-shots (docs/dashboard.md shows three;
# --docs copies them to docs/img). Traffic stays on 127.0.0.1.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${A3P_BUILD_DIR:-$PWD/build}
docs=0
[ "${1:-}" = "--docs" ] && docs=1
command -v "${A3P_CHROMIUM:-chromium}" >/dev/null 2>&1 || [ -x "${A3P_CHROMIUM:-/usr/bin/chromium}" ] ||
  { echo "check-dashboard: no chromium (scripts/setup.sh installs Debian's)" >&2; exit 1; }
for dir in clients/dashboard tests/dashboard; do
  [ -d "$dir/node_modules" ] || (cd "$dir" && npm ci --no-audit --no-fund --silent >/dev/null)
done
clients/dashboard/node_modules/.bin/tsc -p clients/dashboard/tsconfig.json
echo "tsc: the dashboard type-checks (strict)"
shots="$build/dashboard-shots"
(cd tests/dashboard && node dashboard.mjs "$build" "$shots")
if [ "$docs" -eq 1 ]; then
  cp "$shots/fleet.png" docs/img/dashboard-fleet.png
  cp "$shots/task-r0.png" docs/img/dashboard-task.png
  cp "$shots/compare.png" docs/img/dashboard-compare.png
  echo "copied three screenshots to docs/img"
fi
