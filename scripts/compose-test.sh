#!/usr/bin/env bash
# docker/compose.yaml validated, then brought up for real: a3pd behind the TLS edge, with the
# "monitoring" profile's Prometheus, and checked from outside as a newcomer would use it: HTTPS
# with a token through the edge; no token, plain HTTP and an unverified certificate refused;
# events streamed unbuffered; a backup through the edge; Prometheus scraping a3pd with the reader
# token and the alert rules loaded. Run by scripts/container-test.sh (which picks the engine and
# builds a3pd's image as $1, in its scratch folder $2).
#
# With Docker as it is; with podman through scripts/docker_on_podman.py (first on PATH as
# `docker`), which moves the services onto the host network (no bridge networks in this
# sandbox: services on 127.0.0.1 with free ports instead of their names), runs docker-compose
# against podman's Docker API and the health checks podman runs only when asked.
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
CE=("$engine")
if [ "$engine" = podman ]; then
  ce_configure_podman
  ce_docker_shim "$work/shim"
fi
docker compose version >/dev/null 2>&1 || command -v docker-compose >/dev/null 2>&1 ||
  { echo "compose-test: no docker compose nor docker-compose" >&2; exit 1; }

# The secrets a newcomer makes (docs/ops.md), in the scratch folder.
secrets="$work/secrets"
mkdir -p "$secrets"
head -c 32 /dev/urandom | base64 > "$secrets/admin.token"
head -c 32 /dev/urandom | base64 > "$secrets/reader.token"
openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=robots.lab \
  -addext subjectAltName=DNS:robots.lab -keyout "$secrets/tls.key" -out "$secrets/tls.crt" 2>/dev/null
ce_secret_perms "$secrets"/*
export A3P_SECRETS="$secrets"
file="$root/docker/compose.yaml"
edge_port="$(free_port)"
prom_port="$(free_port)"
export A3P_EDGE_PORT="$edge_port" A3P_PROMETHEUS_PORT="$prom_port"
project="a3p-test-$$"
compose=(docker compose -p "$project" -f "$file" --profile monitoring)

check "docker/compose.yaml is valid (docker compose config)" "${compose[@]}" config -q

# a3pd's image is the one container-test.sh built; the edge's and Prometheus' are built here.
"${CE[@]}" tag "$a3pd_image" a3p:local
down() { "${compose[@]}" down -v -t 20 >/dev/null 2>&1 || true; [ "$engine" = docker ] || docker shim-stop; }
trap '[ -n "${A3P_KEEP:-}" ] || down' EXIT
timeout 300 "${compose[@]}" up -d --wait >"$work/compose-up.log" 2>&1 || { cat "$work/compose-up.log"; exit 1; }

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
    [ "$(grep -o '"name":"A3p[A-Za-z]*"' <<<"$r" | sort -u | wc -l)" -eq \
      "$(grep -c -- '- alert: A3p' "$root/docker/prometheus/alerts.yml")" ]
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

down
trap - EXIT
[ "$failures" -eq 0 ] || { echo "compose-test: $failures check(s) FAILED"; exit 1; }
