#!/usr/bin/env bash
# The cluster fault test: a replicated PostgreSQL on loopback (scripts/cluster.sh), then
# tests/cluster_fault_test.cc against it, then everything stopped by PID and its folder removed,
# whatever happened. Usage: cluster-test.sh PATH/TO/cluster_test. Exit 77 (skipped) when Patroni
# or etcd is missing, except in CI (CI=true), where that fails.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
test_binary="${1:?usage: cluster-test.sh PATH/TO/cluster_test}"
for tool in patroni etcd etcdctl psql curl; do
  if ! command -v "$tool" >/dev/null; then
    echo "cluster-test: $tool is missing (scripts/setup.sh installs it)" >&2
    [ "${CI:-}" = true ] && exit 1
    exit 77
  fi
done
A3P_CLUSTER_RUN="$(mktemp -d "${TMPDIR:-/tmp}/a3p-cluster.XXXXXX")"
export A3P_CLUSTER_RUN
trap '"$root/scripts/cluster.sh" down' EXIT
t0=$(date +%s)
if ! db="$("$root/scripts/cluster.sh" up)"; then
  tail -n 20 "$A3P_CLUSTER_RUN"/logs/*.log >&2 || true
  exit 1
fi
status=0
A3P_CLUSTER_DB="$db" A3P_CLUSTER_SH="$root/scripts/cluster.sh" "$test_binary" || status=$?
if [ "$status" -ne 0 ]; then
  echo "cluster-test: failed; the last of a3pd's log:" >&2
  tail -n 30 "$A3P_CLUSTER_RUN/a3pd.log" >&2 || true
fi
echo "cluster-test: $(($(date +%s) - t0)) s with the cluster up" >&2
exit "$status"
