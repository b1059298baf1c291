#!/usr/bin/env bash
# The monitoring files in docker/: the alert rules (promtool check rules, and their unit tests
# with promtool test rules), the Prometheus config (promtool check config), and the Grafana
# board against this build's a3pd's /metrics (tests/ops/check_grafana.mjs). promtool is Debian's
# prometheus package (scripts/setup.sh). Traffic stays on 127.0.0.1.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${A3P_BUILD_DIR:-$PWD/build}
work=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT
promtool check rules docker/prometheus/alerts.yml
promtool test rules docker/prometheus/alerts_test.yml
# The config names a token file the container mounts: point it at a temporary one here.
cp docker/prometheus/alerts.yml "$work/"
echo "not-a-real-token" >"$work/reader.token"
sed "s|/run/secrets/a3p_reader_token|$work/reader.token|" docker/prometheus/prometheus.yml >"$work/prometheus.yml"
promtool check config "$work/prometheus.yml"

"$build/bin/a3pd" --db "$work/a3p.db" --listen 127.0.0.1:0 --no-request-log >"$work/out" 2>"$work/err" &
pid=$!
for _ in $(seq 100); do grep -q '^listening on' "$work/out" 2>/dev/null && break; sleep 0.05; done
url="http://$(sed -n 's/^listening on //p' "$work/out")"
# One outcome and one request, so that the per-task and per-route series exist.
python3 - "$url" >"$work/metrics.txt" <<'PY'
import sys, urllib.request
url = sys.argv[1]
post = urllib.request.Request(url + "/v1/robots/r/tasks/t/outcomes", method="POST",
                              data=b'{"state":"A","approach":"x","duration":1}',
                              headers={"Content-Type": "application/json"})
urllib.request.urlopen(post).read()
sys.stdout.write(urllib.request.urlopen(url + "/metrics").read().decode())
PY
node tests/ops/check_grafana.mjs docker/grafana/a3p-dashboard.json "$work/metrics.txt"
