#!/usr/bin/env bash
# The API description as third-party tools use it (npm packages pinned by tests/api's lockfile):
#   1. redocly lint and spectral lint, warnings failing, of schemas/openapi.yaml (many files)
#      and of the bundled build/openapi.json a3pd serves;
#   2. openapi-typescript on a3pd's /v1/openapi.json: the types must be the committed
#      clients/ts/src/api.d.ts, and the typed client must compile with tsc;
#   3. prism proxy --errors in front of a real a3pd: the simulator, the route suite
#      (tests/api/routes.mjs, every route and error status), the compiled TypeScript client
#      (tests/api/ts_client.mjs) and the CLI go through it; any answer that does not match the
#      description fails.
# Needs a build: $A3P_BUILD_DIR, default build/ (scripts/build.sh). Traffic stays on 127.0.0.1.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
api=tests/api
if [ ! -d "$api/node_modules/@stoplight/prism-cli" ]; then
  (cd "$api" && npm ci --no-audit --no-fund --silent >/dev/null)
fi
bin=$root/$api/node_modules/.bin
build=${A3P_BUILD_DIR:-$root/build}
bundle=$build/openapi.json
[ -f "$bundle" ] || { echo "check-api: no $bundle (build first)" >&2; exit 1; }
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT

echo "== lint"
if ! "$bin/redocly" lint --config "$api/redocly.yaml" schemas/openapi.yaml "$bundle" >"$work/redocly.log" 2>&1; then
  cat "$work/redocly.log" >&2
  exit 1
fi
grep -E "validated|valid" "$work/redocly.log"
"$bin/spectral" lint -q -r "$api/.spectral.yaml" -F warn schemas/openapi.yaml "$bundle"
echo "spectral: no warning or error"

echo "== a3pd"
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
"$build/bin/a3pd" --db "$work/a3p.db" --listen 127.0.0.1:0 --new-admin-token --no-request-log \
  --max-body 1048576 --query-budget 1 >"$work/a3pd.out" 2>"$work/a3pd.err" &
pids+=($!)
for _ in $(seq 100); do grep -q "admin token" "$work/a3pd.out" 2>/dev/null && break; sleep 0.1; done
daemon_port=$(sed -n 's/^listening on 127.0.0.1:\([0-9]*\).*/\1/p' "$work/a3pd.out")
token=$(sed -n 's/^admin token[^:]*: //p' "$work/a3pd.out")
[ -n "$daemon_port" ] && [ -n "$token" ] || { cat "$work/a3pd.out" "$work/a3pd.err" >&2; exit 1; }
echo "== codegen"
# From the daemon, as a newcomer would: the served document is the bundle, and generates.
node -e 'const [u, f] = process.argv.slice(1);
  fetch(u).then((r) => r.text()).then((t) => {
    if (t !== require("fs").readFileSync(f, "utf8")) { console.error(`${u} is not ${f}`); process.exit(1); }
  });' "http://127.0.0.1:$daemon_port/v1/openapi.json" "$bundle"
"$bin/openapi-typescript" "http://127.0.0.1:$daemon_port/v1/openapi.json" -o "$work/api.d.ts" >/dev/null 2>&1
if ! diff -q "$work/api.d.ts" clients/ts/src/api.d.ts >/dev/null; then
  echo "clients/ts/src/api.d.ts is not what openapi-typescript makes of the description: regenerate it with" >&2
  echo "  $api/node_modules/.bin/openapi-typescript build/openapi.json -o clients/ts/src/api.d.ts" >&2
  exit 1
fi
"$bin/tsc" -p clients/ts/tsconfig.json
echo "openapi-typescript: types from /v1/openapi.json current; tsc compiled clients/ts"

echo "== prism proxy --errors over real traffic"
prism_port=$(free_port)
"$bin/prism" proxy "$bundle" "http://127.0.0.1:$daemon_port" --errors --host 127.0.0.1 \
  --port "$prism_port" >"$work/prism.log" 2>&1 &
pids+=($!)
for _ in $(seq 300); do grep -q "Prism is listening" "$work/prism.log" && break; sleep 0.1; done
grep -q "Prism is listening" "$work/prism.log" || { cat "$work/prism.log" >&2; exit 1; }
proxy="http://127.0.0.1:$prism_port"
export A3P_TOKEN=$token

"$build/bin/a3p-corridor" --server "$proxy" --robot sim --episodes 200 --quiet >/dev/null
node "$api/routes.mjs" "$proxy" "http://127.0.0.1:$daemon_port" "$token"
# The typed TypeScript client, compiled, through the proxy too.
mkdir -p "$work/ts" && echo '{"type": "module"}' >"$work/ts/package.json"
"$bin/tsc" -p clients/ts/tsconfig.json --noEmit false --outDir "$work/ts"
node "$api/ts_client.mjs" "$work/ts/a3p.js" "$proxy" "$token"
cli="$build/bin/a3p --server $proxy"
for args in "robots" "summary" "table --robot sim --task corridor" "history --robot sim --task corridor" \
    "decision --robot sim --task corridor --state START --risk 0" \
    "decision --robot sim --task corridor --state START --risk 1 --explore" \
    "explore --robot sim --task corridor --state START" "policy --robot sim --task corridor --risk 1" \
    "risk-curve --robot sim --task corridor --steps 5" "task get --robot sim --task corridor" \
    "report --robot sim --task corridor --state START --approach tuck --duration 20.1 --report-id cli-1" \
    "token list"; do
  $cli $args >/dev/null || { echo "a3p $args failed through the proxy" >&2; exit 1; }
done
requests=$(grep -c "Request received" "$work/prism.log" || true)
violations=$(grep -ciE "violation" "$work/prism.log" || true)
echo "prism: $requests requests proxied, $violations violations"
if [ "$violations" -ne 0 ]; then grep -iE -B2 "violation" "$work/prism.log" | head -40 >&2; exit 1; fi
