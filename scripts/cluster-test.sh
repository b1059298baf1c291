#!/usr/bin/env bash
# The cluster fault test: a replicated PostgreSQL on loopback (scripts/cluster.sh), then
# tests/cluster_fault_test.cc against it (three a3pd nodes and an nginx edge, which it starts), then everything stopped by PID and its folder removed,
# whatever happened. Usage: cluster-test.sh PATH/TO/cluster_test. Exit 77 (skipped) when Patroni
# or etcd is missing, except in CI (CI=true), where that fails.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
test_binary="${1:?usage: cluster-test.sh PATH/TO/cluster_test}"
missing() {
  echo "cluster-test: $1 is missing (scripts/setup.sh installs it)" >&2
  [ "${CI:-}" = true ] && exit 1
  exit 77
}
for tool in patroni etcd etcdctl psql curl ss pgrep setpriv timeout; do
  command -v "$tool" >/dev/null || missing "$tool"
done
[ -x /usr/lib/postgresql/15/bin/initdb ] || missing "PostgreSQL 15's server (initdb)"
[ -x /usr/sbin/nginx ] || missing "nginx (the edge)"
A3P_CLUSTER_RUN="$(mktemp -d "${TMPDIR:-/tmp}/a3p-cluster.XXXXXX")"
export A3P_CLUSTER_RUN
trap '"$root/scripts/cluster.sh" down' EXIT
t0=$(date +%s)
if ! db="$("$root/scripts/cluster.sh" up)"; then
  tail -n 20 "$A3P_CLUSTER_RUN"/logs/*.log >&2 || true
  exit 1
fi
status=0
# Bounded below ctest's own timeout, whose SIGKILL would leave the trap unrun (a later run's
# "up" stops what it left, by the PIDs in its folder).
A3P_CLUSTER_DB="$db" A3P_CLUSTER_SH="$root/scripts/cluster.sh" timeout -k 10 600 "$test_binary" ||
  status=$?
if [ "$status" -ne 0 ]; then
  echo "cluster-test: failed; the last of each a3pd node's log and the edge's:" >&2
  tail -n 20 "$A3P_CLUSTER_RUN"/a3pd-*.log "$A3P_CLUSTER_RUN/edge/nginx.err" >&2 || true
fi
echo "cluster-test: $(($(date +%s) - t0)) s, bringing the cluster up included" >&2
exit "$status"
