#!/usr/bin/env bash
# docs/ops.md's "Deploying" run as written: every ```sh block of the section, in order, in one
# shell, at the root of a scratch copy of the repository whose build/ is this build's, as a
# reader would type them. Then a few facts the commands should have made true. Run by
# scripts/container-test.sh (which picks the engine and makes the base images) with its scratch
# folder as $1.
#
# With podman, `docker` is scripts/docker_on_podman.py (the whole translation: the host network,
# no systemd) and `sudo`, for root without one, runs the command itself. The commands use the
# docs' own names and ports (7433 and 8443 on 127.0.0.1, the container a3pd, the project a3p):
# those must be free here, and everything the commands make is removed at the end.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
# shellcheck source=scripts/container-lib.sh
source "$root/scripts/container-lib.sh"
work="$1"
build="${A3P_BUILD_DIR:-$root/build}"
engine="${engine:-podman}"
[ -x "$build/bin/a3p" ] || { echo "docs-deploying-test: no $build/bin/a3p (A3P_BUILD_DIR)" >&2; exit 1; }
for port in 7433 8443; do
  if python3 -c "import socket,sys; s=socket.socket(); s.bind(('127.0.0.1', $port))" 2>/dev/null; then
    continue
  fi
  echo "docs-deploying-test: 127.0.0.1:$port is in use; the docs' commands need it" >&2
  exit 1
done
if [ "$engine" = podman ]; then
  ce_configure_podman
  ce_docker_shim "$work/docs-shim"
fi
if docker container inspect a3pd >/dev/null 2>&1; then
  echo "docs-deploying-test: a container named a3pd exists; the docs' commands make one" >&2
  exit 1
fi

# The repository as a fresh clone has it (with any uncommitted change), and this build.
copy="$work/docs-repo"
mkdir -p "$copy"
(cd "$root" && git ls-files -co --exclude-standard -z | while IFS= read -r -d '' f; do
  [ -e "$f" ] && printf '%s\0' "$f"
done | tar --null -T - -cf -) | tar -C "$copy" -xf -
ln -s "$build" "$copy/build"

# The section's shell blocks, in order.
script="$work/deploying.sh"
awk '/^## /{in_section = ($0 ~ /^## Deploying/)}
     in_section && /^```sh$/ {in_block = 1; next}
     in_section && in_block && /^```$/ {in_block = 0; print ""; next}
     in_section && in_block {print}' "$root/docs/ops.md" > "$script"
blocks="$(awk '/^## /{s = ($0 ~ /^## Deploying/)} s && /^```sh$/' "$root/docs/ops.md" | wc -l)"

compose=(docker compose -f docker/compose.yaml -p a3p)
cleanup() {
  set +e
  (
    cd "$copy"
    docker rm -f -t 5 a3pd
    "${compose[@]}" down -v -t 20
    docker volume rm -f a3p-data
    docker rmi -f a3p
    [ "$engine" = docker ] || docker shim-stop
  ) >/dev/null 2>&1
}
trap cleanup EXIT

failures=0
check() {
  local what="$1"
  shift
  if "$@"; then printf '  ok      %s\n' "$what"; else printf '  FAILED  %s\n' "$what"; failures=$((failures + 1)); fi
}

echo "docs-deploying-test: the $blocks shell blocks of docs/ops.md \"Deploying\" ($(grep -cv '^\s*$' "$script") lines)"
ran() {
  (cd "$copy" && env -u A3P_SERVER -u A3P_TOKEN -u A3P_CA_FILE \
    timeout 1200 bash -euo pipefail -x "$script") >"$work/deploying.log" 2>&1
}
start=$SECONDS
if ! check "they run as written, each command exiting 0" ran; then
  tail -n 40 "$work/deploying.log" | sed 's/^/    /'
fi
echo "  ($((SECONDS - start)) s; the log: $work/deploying.log while A3P_KEEP is set)"
log() { grep -q "$1" "$work/deploying.log"; }
check "the single container answered the CLI from the host" log '^0 robots\|robots, .* tasks'
check "the robot's token was made through the edge" log 'pr2 in the lab'
check "the backup was restored into the compose volume" log '^restored /backups/a3p-'
check "the backup in the single container's volume was restored" log '^restored /data/backup.db'
perms() { [ "$(stat -c '%a %g' "$copy/docker/secrets/tls.key")" = "640 10433" ]; }
check "the TLS key is readable by group 10433 only (640)" perms
volume() { docker volume inspect a3p_a3p-data >/dev/null 2>&1; }
check "compose's volume is a3p_a3p-data" volume

[ -n "${A3P_KEEP:-}" ] && trap - EXIT
[ "$failures" -eq 0 ] || { echo "docs-deploying-test: $failures check(s) FAILED"; exit 1; }
