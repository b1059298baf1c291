#!/usr/bin/env bash
# The main job: install what is missing, build, start a3pd on ./a3p.db, run the corridor simulator
# against it (a robot learning the paper's corridor over HTTP), print what it learned and the
# dashboard's address, and leave the daemon serving until Ctrl-C (when not on a terminal, it stops by itself after the demo).
#   EPISODES=N scripts/demo.sh    (default 10000)
set -euo pipefail
cd "$(dirname "$0")/.."
A3P_TARGETS="a3pd a3p a3p-corridor" scripts/build.sh
episodes="${EPISODES:-10000}"
bin=build/bin
log=$(mktemp)
out=$(mktemp)
start_daemon() {
  "$bin/a3pd" --listen "$1" --db ./a3p.db --no-request-log >"$out" 2>"$log" &
  daemon=$!
  for _ in $(seq 100); do
    grep -q '^listening on' "$out" 2>/dev/null && return 0
    kill -0 "$daemon" 2>/dev/null || return 1
    sleep 0.05
  done
  return 1
}
start_daemon "${A3P_LISTEN:-127.0.0.1:7433}" || start_daemon 127.0.0.1:0 || { cat "$log" >&2; exit 1; }
trap 'kill "$daemon" 2>/dev/null; wait "$daemon" 2>/dev/null; rm -f "$log" "$out"' EXIT
url="http://$(sed -n 's/^listening on //p' "$out")"
echo "a3pd is serving $url (database ./a3p.db)"
echo "simulating $episodes corridor episodes of robot pr2 over HTTP..."
"$bin/a3p-corridor" --server "$url" --robot pr2 --task corridor --episodes "$episodes"
echo
echo "the CLI asks the same daemon:  A3P_SERVER=$url $bin/a3p risk-curve --robot pr2 --task corridor"
echo "the dashboard shows what pr2 learned:  $url/#/task/pr2/corridor   (fleet: $url/)"
if [ -t 0 ] && [ -t 1 ]; then
  echo "a3pd keeps serving $url - Ctrl-C stops it."
  wait "$daemon" || true
fi
