#!/usr/bin/env bash
# Bundles the dashboard (clients/dashboard) into OUT_DIR: index.html, app.js (our TypeScript and
# uPlot, minified by esbuild) and app.css. Run by the build (server/CMakeLists.txt); installs the
# pinned npm packages first when they are missing (package-lock.json; nothing else is fetched).
set -euo pipefail
out="${1:?usage: build-dashboard.sh OUT_DIR}"
src="$(cd "$(dirname "$0")/../clients/dashboard" && pwd)"
if [ ! -x "$src/node_modules/.bin/esbuild" ]; then
  command -v npm >/dev/null || { echo "build-dashboard: npm is needed (or -DA3P_DASHBOARD=OFF)" >&2; exit 1; }
  (cd "$src" && npm ci --no-audit --no-fund --silent >/dev/null)
fi
mkdir -p "$out"
"$src/node_modules/.bin/esbuild" "$src/src/main.ts" --bundle --minify --format=iife \
  --target=es2020 --log-level=warning --outfile="$out/app.js"
"$src/node_modules/.bin/esbuild" "$src/src/style.css" --bundle --minify --log-level=warning \
  --outfile="$out/app.css"
cp "$src/index.html" "$out/index.html"
