#!/usr/bin/env bash
# Builds docker/Dockerfile and runs the image for real (docs/ops.md, "Deploying"), then brings up
# docker/compose.yaml: the TLS edge in front of a3pd, with Prometheus. With Docker where an engine
# answers; else podman, configured here for a machine with no engine and no registry (the base
# images debootstrapped; scripts/container-lib.sh). ctest runs it as Container.image.
#
# Checks: the user is the fixed UID 10433; health on a non-default port (the probe follows the
# configured address); an outcome posted and read back; `stop` exits 0 within its timeout; a
# restart on the same volume keeps the outcome; the simulator runs inside against a3pd; `--user`
# with another UID works on a fresh volume; a root-owned bind mount is refused with the folder
# and the fix named; `a3p backup` inside writes to the WORKDIR; then the compose stack: HTTPS
# with a token through the edge, plain HTTP and a missing token refused, Prometheus scraping;
# then docs/ops.md's "Deploying" commands as written (scripts/docs-deploying-test.sh).
#
# Without systemd podman logs "unable to get systemd connection" for each health check timer it
# cannot make: harmless (the script runs the checks itself), kept out of the output in
# $work/engine.log. Traffic goes to 127.0.0.1 only (host network). Everything made is removed at the end; the base
# images and build layers are kept in $A3P_CONTAINER_CACHE (~/.cache/a3p-containers) for the
# next run.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
# shellcheck source=scripts/container-lib.sh
source "$root/scripts/container-lib.sh"

work="$(mktemp -d /tmp/a3p-container-test.XXXXXX)"
chmod 755 "$work"
tag="a3p-test:$$"
prefix="a3p-test-$$"
failures=0
cleanup() {
  set +e
  "${CE[@]}" ps -a --format '{{.Names}}' 2>/dev/null | grep "^$prefix" | xargs -r "${CE[@]}" rm -f -t 0 >/dev/null 2>&1
  "${CE[@]}" volume ls --format '{{.Name}}' 2>/dev/null | grep "^$prefix" | xargs -r "${CE[@]}" volume rm -f >/dev/null 2>&1
  "${CE[@]}" rmi -f "$tag" >/dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT

check() {  # check WHAT COMMAND...: runs it, says ok or FAILED
  local what="$1"
  shift
  if "$@"; then
    printf '  ok      %s\n' "$what"
  else
    printf '  FAILED  %s\n' "$what"
    failures=$((failures + 1))
  fi
}

free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# Waits up to $2 seconds for container $1's health check to pass (podman runs it on demand: no
# systemd timers here; Docker runs it itself).
wait_healthy() {
  local name="$1" budget="$2" start=$SECONDS
  while [ $((SECONDS - start)) -lt "$budget" ]; do
    if [ "$engine" = podman ]; then
      podman healthcheck run "$name" >/dev/null 2>&1 && return 0
    else
      [ "$(docker inspect -f '{{.State.Health.Status}}' "$name" 2>/dev/null)" = healthy ] && return 0
    fi
    sleep 1
  done
  return 1
}

ce_pick_engine
dockerfile_debian="$(sed -n 's/^ARG DEBIAN=//p' "$root/docker/Dockerfile")"
ce_base_image "docker.io/library/debian:$dockerfile_debian"
ce_base_image "docker.io/library/debian:$dockerfile_debian-slim"

build_flags=()
[ "$engine" = podman ] && build_flags+=(--format docker --network host)  # keep HEALTHCHECK
# npm in the build trusts what this machine trusts (a TLS-inspecting proxy's CA, say).
ca_bundle=/etc/ssl/certs/ca-certificates.crt
[ -s "$ca_bundle" ] && build_flags+=(--secret "id=ca_bundle,src=$ca_bundle")
ce_log "building docker/Dockerfile (cold: ~5 minutes on 2 cores; cached layers: seconds)"
start=$SECONDS
"${CE[@]}" build -q "${build_flags[@]}" -f "$root/docker/Dockerfile" -t "$tag" "$root" >/dev/null
ce_log "built $tag in $((SECONDS - start)) s, $("${CE[@]}" image inspect -f '{{.Size}}' "$tag" | awk '{printf "%.0f MB", $1/1e6}')"

echo "container-test: the image"
check "runs as the fixed user 10433:10433" \
  test "$("${CE[@]}" run --rm --network host --no-healthcheck --entrypoint id "$tag" -u):$("${CE[@]}" run --rm --network host --no-healthcheck --entrypoint id "$tag" -g)" = "10433:10433"
check "has no curl (the probe is a3p health)" \
  test "$("${CE[@]}" run --rm --network host --no-healthcheck --entrypoint sh "$tag" -c 'command -v curl || echo none')" = none
has_healthcheck() {
  [[ "$("${CE[@]}" image inspect -f '{{json .Config.Healthcheck}}' "$tag")" == *'"health"'* ]]
}
check "keeps HEALTHCHECK (a3p health)" has_healthcheck
check "WORKDIR is /data" test "$("${CE[@]}" image inspect -f '{{.Config.WorkingDir}}' "$tag")" = /data

port="$(free_port)"
head -c 32 /dev/urandom | base64 | tr -d '\n=' > "$work/admin.token"
ce_secret_perms "$work/admin.token"
token="$(cat "$work/admin.token")"
api="http://127.0.0.1:$port"
run_a3pd() {  # run_a3pd NAME VOLUME [extra run args]
  local name="$1" volume="$2"
  shift 2
  "${CE[@]}" run -d --name "$name" --network host -v "$volume:/data" \
    -v "$work/admin.token:/run/secrets/a3p_admin_token:ro" \
    -e A3P_ADMIN_TOKEN_FILE=/run/secrets/a3p_admin_token -e "A3P_LISTEN=127.0.0.1:$port" \
    -e A3P_NO_REQUEST_LOG=true "$@" "$tag" >/dev/null 2>>"$work/engine.log"
}
auth=(-H "Authorization: Bearer $token")

echo "container-test: a3pd on port $port (not the default 7433)"
run_a3pd "$prefix-1" "$prefix-data"
check "healthy within 30 s (the probe reads the configured address)" wait_healthy "$prefix-1" 30
post_outcome() {
  curl -fsS -o /dev/null "${auth[@]}" -H 'Content-Type: application/json' \
    -d '{"outcomes":[{"state":"DOOR","approach":"auto","duration":4.25,"report_id":"ct-1"}]}' \
    "$api/v1/robots/ct/tasks/door/outcomes"
}
check "an outcome is acknowledged" post_outcome
read_back() {
  local table
  table="$(curl -fsS "${auth[@]}" "$api/v1/robots/ct/tasks/door/table")" &&
    [[ "$table" =~ \"outcomes\":1[,}] ]]
}
check "and read back" read_back
stop_start=$SECONDS
"${CE[@]}" stop -t 20 "$prefix-1" >/dev/null 2>>"$work/engine.log"
check "stop exits 0 within its 20 s timeout ($((SECONDS - stop_start)) s)" \
  test "$("${CE[@]}" inspect -f '{{.State.ExitCode}}' "$prefix-1")" = 0 -a $((SECONDS - stop_start)) -lt 20
no_errors_logged() { ! "${CE[@]}" logs "$1" 2>&1 | grep -i 'error\|fatal'; }
check "nothing went wrong in its log" no_errors_logged "$prefix-1"
"${CE[@]}" rm "$prefix-1" >/dev/null 2>>"$work/engine.log"

run_a3pd "$prefix-2" "$prefix-data"
check "restarted on the same volume: healthy" wait_healthy "$prefix-2" 30
check "the outcome survived the restart" read_back
check "the simulator runs inside against it (200 corridor episodes)" \
  "${CE[@]}" exec -e "A3P_TOKEN=$token" "$prefix-2" a3p-corridor --server "$api" --episodes 200 --seed 3 --quiet
check "a3p backup inside writes to the WORKDIR (the daemon found without --server)" \
  "${CE[@]}" exec -e "A3P_TOKEN=$token" "$prefix-2" a3p backup --out backup.db
check "the backup is on the volume" "${CE[@]}" exec "$prefix-2" test -s /data/backup.db
"${CE[@]}" stop -t 20 "$prefix-2" >/dev/null 2>>"$work/engine.log"

echo "container-test: volumes and users"
run_a3pd "$prefix-3" "$prefix-other" --user 54321 --group-add 10433  # reads the token (640)
check "--user 54321 on a fresh volume: healthy" wait_healthy "$prefix-3" 30
"${CE[@]}" rm -f -t 5 "$prefix-3" >/dev/null 2>>"$work/engine.log"
mkdir -p "$work/rootdir"
chmod 755 "$work/rootdir"
"${CE[@]}" run --name "$prefix-4" --network host --no-healthcheck -v "$work/rootdir:/data" \
  -e "A3P_LISTEN=127.0.0.1:$port" "$tag" >"$work/refused.log" 2>&1 || true
check "a root-owned bind mount: refused, with the folder and the fix named" \
  grep -q "permission denied: a3pd (uid 10433, gid 10433) cannot create /data/a3p.db in /data (owner uid 0.*chown" "$work/refused.log"
check "and exit status 2" test "$("${CE[@]}" inspect -f '{{.State.ExitCode}}' "$prefix-4")" = 2

echo "container-test: docker/compose.yaml"
engine="$engine" "$root/scripts/compose-test.sh" "$tag" "$work" || failures=$((failures + 1))

echo "container-test: docs/ops.md \"Deploying\", as written"
engine="$engine" "$root/scripts/docs-deploying-test.sh" "$work" || failures=$((failures + 1))

if [ "$failures" -ne 0 ]; then
  echo "container-test: $failures check(s) FAILED"
  exit 1
fi
echo "container-test: all checks passed"
