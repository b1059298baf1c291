#!/usr/bin/env bash
# docker/compose.yaml validated, then brought up for real: a3pd behind the TLS edge, with the
# "monitoring" profile's Prometheus, and checked from outside as a newcomer would use it: HTTPS
# with a token through the edge; no token, plain HTTP and an unverified certificate refused;
# events streamed unbuffered; a backup through the edge; Prometheus scraping a3pd with the reader
# token and the alert rules loaded. Run by scripts/container-test.sh (which picks the engine and
# builds a3pd's image as $1, in its scratch folder $2).
#
# Where Docker runs: `docker compose up --wait` on the file as it is. With podman: the file as
# `docker-compose config` resolves it, moved onto the host network (no bridge networks in this
# sandbox: services on 127.0.0.1 with free ports instead of their names), run by docker-compose
# against podman's Docker API (`podman system service`; podman-compose 1.0 cannot run services
# on the host network). podman runs health checks only when asked here (no systemd timers), so
# this script asks every second while compose waits for a3pd to be healthy.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
# shellcheck source=scripts/container-lib.sh
source "$root/scripts/container-lib.sh"
a3pd_image="$1"
work="$2"
failures=0
check() {
  local what="$1"
  shift
  if "$@"; then printf '  ok      %s\n' "$what"; else printf '  FAILED  %s\n' "$what"; failures=$((failures + 1)); fi
}
free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
engine="${engine:-podman}"
[ "$engine" = podman ] && ce_configure_podman
CE=("$engine")

compose_cli=()
if docker compose version >/dev/null 2>&1 && [ "$engine" = docker ]; then
  compose_cli=(docker compose)
elif command -v docker-compose >/dev/null 2>&1; then
  compose_cli=(docker-compose)
fi
[ ${#compose_cli[@]} -gt 0 ] || { echo "compose-test: no docker compose nor docker-compose" >&2; exit 1; }

# The secrets a newcomer makes (docker/compose.yaml's header), in the scratch folder.
secrets="$work/secrets"
mkdir -p "$secrets"
head -c 32 /dev/urandom | base64 | tr -d '\n=' > "$secrets/admin.token"
head -c 32 /dev/urandom | base64 | tr -d '\n=' > "$secrets/reader.token"
openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=robots.lab \
  -addext subjectAltName=DNS:robots.lab -keyout "$secrets/tls.key" -out "$secrets/tls.crt" 2>/dev/null
chmod 644 "$secrets"/*
export A3P_SECRETS="$secrets"
file="$root/docker/compose.yaml"

check "docker/compose.yaml is valid (${compose_cli[*]} config)" \
  "${compose_cli[@]}" -f "$file" --profile monitoring config -q

edge_port="$(free_port)"
prom_port="$(free_port)"
a3pd_port=7433
project="a3p-test-$$"
if [ "$engine" = docker ]; then
  export A3P_EDGE_PORT="$edge_port" A3P_PROMETHEUS_PORT="$prom_port"
  docker tag "$a3pd_image" a3p:local
  compose=(docker compose -p "$project" -f "$file" --profile monitoring)
  compose_down="${compose[*]} down -v -t 20"
  "${compose[@]}" up -d --build --wait
else
  a3pd_port="$(free_port)"
  # Images as compose would build them, from the same Dockerfiles.
  podman tag "$a3pd_image" a3p:local
  for svc in edge:nginx prometheus:prometheus; do
    podman build -q --format docker --network host -f "$root/docker/${svc#*:}/Dockerfile" \
      -t "a3p-${svc%%:*}:local" "$root" >/dev/null
  done
  # The scrape config, pointed at a3pd's host port.
  mkdir -p "$work/prometheus"
  cp "$root/docker/prometheus/alerts.yml" "$work/prometheus/"
  sed "s/'a3pd:7433'/'127.0.0.1:$a3pd_port'/; s/scrape_interval: 15s/scrape_interval: 2s/" \
    "$root/docker/prometheus/prometheus.yml" > "$work/prometheus/prometheus.yml"
  "${compose_cli[@]}" -f "$file" --profile monitoring config > "$work/resolved.yaml"
  python3 - "$work/resolved.yaml" "$work/compose.yaml" "$a3pd_port" "$edge_port" "$prom_port" \
    "$work/prometheus" <<'PY'
import sys, yaml
src, dst, a3pd, edge, prom, promdir = sys.argv[1:]
c = yaml.safe_load(open(src))
for name, s in c["services"].items():
    s.pop("build", None)
    s.pop("ports", None)
    s.pop("networks", None)
    s["network_mode"] = "host"
env = c["services"]["a3pd"]["environment"]
env["A3P_LISTEN"] = f"127.0.0.1:{a3pd}"
edge_env = c["services"]["edge"]["environment"]
edge_env["A3P_UPSTREAM"] = f"127.0.0.1:{a3pd}"
edge_env["A3P_EDGE_LISTEN"] = f"127.0.0.1:{edge}"
p = c["services"]["prometheus"]
p["volumes"] = [v if not str(v).startswith(("./prometheus", "/")) or "/etc/prometheus" not in str(v)
                else f"{promdir}:/etc/prometheus:ro" for v in p["volumes"]]
p["command"] = ["--config.file=/etc/prometheus/prometheus.yml", "--storage.tsdb.path=/prometheus",
                f"--web.listen-address=127.0.0.1:{prom}"]
c.pop("networks", None)
yaml.safe_dump(c, open(dst, "w"))
PY
  podman system service --time=0 "unix://$work/podman.sock" >"$work/podman-service.log" 2>&1 &
  service_pid=$!
  for _ in $(seq 50); do [ -S "$work/podman.sock" ] && break; sleep 0.1; done
  export DOCKER_HOST="unix://$work/podman.sock"
  (
    while kill -0 "$service_pid" 2>/dev/null; do
      for c in $(podman ps --filter "label=com.docker.compose.project=$project" --format '{{.Names}}'); do
        podman healthcheck run "$c" >/dev/null 2>&1 || true
      done
      sleep 1
    done
  ) &
  compose=(docker-compose -p "$project" -f "$work/compose.yaml" --profile monitoring)
  compose_down="${compose[*]} down -v -t 20; kill $service_pid"
  timeout 180 "${compose[@]}" up -d >"$work/compose-up.log" 2>&1 || { cat "$work/compose-up.log"; exit 1; }
fi
trap '[ -n "${A3P_KEEP:-}" ] || eval "$compose_down" >/dev/null 2>&1 || true' EXIT

edge="https://robots.lab:$edge_port"
tls=(--cacert "$secrets/tls.crt" --resolve "robots.lab:$edge_port:127.0.0.1" -sS --max-time 10)
admin=(-H "Authorization: Bearer $(cat "$secrets/admin.token")")
ready() {
  local start=$SECONDS
  while [ $((SECONDS - start)) -lt 60 ]; do
    curl "${tls[@]}" -fo /dev/null "$edge/readyz" 2>/dev/null && return 0
    sleep 1
  done
  return 1
}
status_of() { curl "${tls[@]}" -o /dev/null -w '%{http_code}' "$@"; }
post() {
  curl "${tls[@]}" -f -o /dev/null "${admin[@]}" -H 'Content-Type: application/json' \
    -d '{"outcomes":[{"state":"DOOR","approach":"auto","duration":3.5,"report_id":"compose-1"}]}' \
    "$edge/v1/robots/ct/tasks/door/outcomes"
}
read_back() {
  local table
  table="$(curl "${tls[@]}" -f "${admin[@]}" "$edge/v1/robots/ct/tasks/door/table")" &&
    [[ "$table" =~ \"outcomes\":1[,}] ]]
}
events() {
  # The first frame comes at once: nothing buffers the stream.
  curl "${tls[@]}" -N --max-time 2 "${admin[@]}" "$edge/v1/events" >"$work/events.txt" 2>/dev/null || true
  grep -q '^retry:' "$work/events.txt"
}
backup() {
  curl "${tls[@]}" -f "${admin[@]}" -o "$work/edge-backup.db" "$edge/v1/backup" &&
    head -c 15 "$work/edge-backup.db" | grep -q 'SQLite format 3'
}
scraped() {
  local start=$SECONDS
  while [ $((SECONDS - start)) -lt 60 ]; do
    [[ "$(curl -fsS "http://127.0.0.1:$prom_port/api/v1/targets" 2>/dev/null)" == *'"health":"up"'* ]] && return 0
    sleep 2
  done
  curl -sS "http://127.0.0.1:$prom_port/api/v1/targets" >&2 || true
  return 1
}
rules() {
  local r
  r="$(curl -fsS "http://127.0.0.1:$prom_port/api/v1/rules")" &&
    [ "$(grep -o '"name":"A3p[A-Za-z]*"' <<<"$r" | sort -u | wc -l)" -eq 5 ]
}

check "the edge answers over HTTPS once a3pd is healthy" ready
check "an outcome posted through the edge with the admin token" post
check "and read back" read_back
check "no token: 401" test "$(status_of "$edge/v1/robots/ct/tasks/door/table")" = 401
check "plain HTTP to the edge: refused (400)" \
  test "$(curl -sS -o /dev/null -w '%{http_code}' --max-time 5 "http://127.0.0.1:$edge_port/readyz")" = 400
check "a client that does not trust the certificate: refused" \
  sh -c "! curl -sS --max-time 5 --resolve robots.lab:$edge_port:127.0.0.1 -o /dev/null https://robots.lab:$edge_port/readyz 2>/dev/null"
check "events stream through the edge unbuffered" events
check "a backup through the edge" backup
check "Prometheus scrapes a3pd with the reader token" scraped
check "Prometheus has the 5 alert rules" rules

eval "$compose_down" >/dev/null 2>&1 || true
trap - EXIT
[ "$failures" -eq 0 ] || { echo "compose-test: $failures check(s) FAILED"; exit 1; }
