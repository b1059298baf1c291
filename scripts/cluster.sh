#!/usr/bin/env bash
# A replicated PostgreSQL 15 on loopback for the cluster fault test (scripts/cluster-test.sh):
# one etcd and two Patroni-managed nodes with synchronous replication (tests/cluster/
# patroni.yml.in). Everything lives in $A3P_CLUSTER_RUN and is stopped by the PIDs kept there.
#
#   cluster.sh up               start it; prints the timings and, last, the connection string
#   cluster.sh down             stop everything (fast: a test's data is thrown away) and wipe
#   cluster.sh primary          the index (0 or 1) of the node that takes writes now
#   cluster.sh kill-primary     kill -9 the primary's Patroni, postmaster and backends, as if its
#                               machine died; prints the index it killed
#   cluster.sh start-node N     start node N's Patroni again (it rewinds and rejoins by itself)
#   cluster.sh wait-sync        wait until a node is the synchronous standby again
#
# Ports: $A3P_CLUSTER_PORT (default 15000) + 379/380 for etcd, + 8/9 for the nodes' REST APIs,
# + 432/433 for PostgreSQL. As root, etcd, Patroni and PostgreSQL run as `postgres` (PostgreSQL
# refuses root); setpriv execs, so the PID kept is the server's own.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
run="${A3P_CLUSTER_RUN:?set A3P_CLUSTER_RUN to a folder for the cluster}"
base="${A3P_CLUSTER_PORT:-15000}"
etcd_port=$((base + 379))
last="${TMPDIR:-/tmp}/a3p-cluster-$base.run"  # the folder of the cluster on these ports
as=()
[ "$(id -u)" -eq 0 ] && as=(env HOME="$run" setpriv --reuid=postgres --regid=postgres --init-groups)

now() { date +%s%3N; }  # milliseconds
since() { local ms=$(($(now) - $1)); printf '%d.%02d' $((ms / 1000)) $((ms % 1000 / 10)); }
code() { curl -s -m 1 -o /dev/null -w '%{http_code}' "http://127.0.0.1:$1$2" 2>/dev/null || true; }
# wait_for SECONDS WHAT COMMAND...: polls COMMAND every 0.1 s, fails after SECONDS.
wait_for() {
  local limit=$1 what=$2 t0
  shift 2
  t0=$(now)
  until "$@"; do
    if (($(now) - t0 > limit * 1000)); then
      echo "cluster: $what not within $limit s (logs in $run/logs)" >&2
      return 1
    fi
    sleep 0.1
  done
}
node_api() { echo $((base + 8 + $1)); }
node_pg() { echo $((base + 432 + $1)); }
is_primary() { [ "$(code "$(node_api "$1")" /primary)" = 200 ]; }
primary() {
  for i in 0 1; do
    if is_primary "$i"; then
      echo "$i"
      return 0
    fi
  done
  return 1
}
any_primary() { primary >/dev/null; }
some_sync() { [ "$(code "$(node_api 0)" /sync)" = 200 ] || [ "$(code "$(node_api 1)" /sync)" = 200 ]; }
etcd_healthy() { etcdctl --endpoints="127.0.0.1:$etcd_port" --dial-timeout=1s endpoint health >/dev/null 2>&1; }
conninfo() {
  echo "host=127.0.0.1,127.0.0.1 port=$(node_pg 0),$(node_pg 1) dbname=a3p user=a3p" \
    "password=a3p-secret target_session_attrs=read-write connect_timeout=2"
}
start_node() {
  "${as[@]}" patroni "$run/conf/pg$1.yml" >>"$run/logs/patroni-pg$1.log" 2>&1 &
  echo $! >"$run/patroni-pg$1.pid"
}
# stop_pid SIGNAL PID NAME: signals PID, if it is still NAME (a PID file may outlive its process,
# and the number be another's since), and waits (bounded) until it is gone.
stop_pid() {
  [ -n "$2" ] && [ "$(cat "/proc/$2/comm" 2>/dev/null)" = "$3" ] || return 0
  kill -"$1" "$2" 2>/dev/null || return 0
  for _ in $(seq 100); do kill -0 "$2" 2>/dev/null || return 0; sleep 0.1; done
  kill -9 "$2" 2>/dev/null || true
}

case "${1:-}" in
  up)
    # A run a killed test left behind (its trap never ran) is stopped first: it holds the ports.
    if [ -f "$last" ] && [ "$(cat "$last")" != "$run" ]; then
      A3P_CLUSTER_RUN="$(cat "$last")" "$0" down || true
    fi
    if [ -n "$(ls -A "$run" 2>/dev/null)" ]; then
      echo "cluster: $run is not empty (up wants a folder of its own)" >&2
      exit 1
    fi
    for p in $etcd_port $((etcd_port + 1)) "$(node_api 0)" "$(node_api 1)" "$(node_pg 0)" "$(node_pg 1)"; do
      if ss -Hltn "sport = :$p" | grep -q .; then
        echo "cluster: port $p is taken (A3P_CLUSTER_PORT moves the cluster's ports)" >&2
        exit 1
      fi
    done
    t0=$(now)
    mkdir -p "$run/logs" "$run/sock" "$run/conf"
    touch "$run/.a3p-cluster"  # down removes only a folder marked so
    echo "$run" >"$last"
    for i in 0 1; do
      sed -e "s#@NAME@#pg$i#g" -e "s#@API@#$(node_api "$i")#g" -e "s#@PG@#$(node_pg "$i")#g" \
        -e "s#@RUN@#$run#g" -e "s#@ETCD@#$etcd_port#g" \
        "$root/tests/cluster/patroni.yml.in" >"$run/conf/pg$i.yml"
    done
    [ "$(id -u)" -eq 0 ] && chown -R postgres:postgres "$run"
    chmod 700 "$run"
    "${as[@]}" etcd --name e0 --data-dir "$run/etcd" \
      --listen-client-urls "http://127.0.0.1:$etcd_port" \
      --advertise-client-urls "http://127.0.0.1:$etcd_port" \
      --listen-peer-urls "http://127.0.0.1:$((etcd_port + 1))" \
      --initial-advertise-peer-urls "http://127.0.0.1:$((etcd_port + 1))" \
      --initial-cluster "e0=http://127.0.0.1:$((etcd_port + 1))" --initial-cluster-state new \
      --initial-cluster-token a3p-test >"$run/logs/etcd.log" 2>&1 &
    echo $! >"$run/etcd.pid"
    wait_for 30 "etcd healthy" etcd_healthy
    echo "cluster: etcd healthy after $(since "$t0") s" >&2
    # Both at once: one wins the leader key and runs initdb, the other copies it.
    start_node 0
    start_node 1
    wait_for 60 "a primary" any_primary
    echo "cluster: a primary after $(since "$t0") s" >&2
    wait_for 60 "a synchronous standby" some_sync
    echo "cluster: a synchronous standby after $(since "$t0") s" >&2
    PGPASSWORD=su-secret psql -h 127.0.0.1 -p "$(node_pg "$(primary)")" -U postgres -qAt \
      -v ON_ERROR_STOP=1 -c "CREATE ROLE a3p LOGIN PASSWORD 'a3p-secret'" \
      -c "CREATE DATABASE a3p OWNER a3p" >/dev/null
    echo "cluster: up after $(since "$t0") s" >&2
    conninfo
    ;;
  down)
    [ -f "$run/.a3p-cluster" ] || exit 0  # not a folder up made: nothing of ours to stop
    # The edge and the a3pd nodes first (the fault test writes their PIDs: they outlive a test
    # that was killed), then Patroni (so that it restarts nothing), then an immediate shutdown
    # of the postmasters.
    stop_pid KILL "$(cat "$run/nginx.pid" 2>/dev/null)" nginx
    for f in "$run"/a3pd*.pid; do
      [ -f "$f" ] || continue
      kill -CONT "$(cat "$f")" 2>/dev/null || true  # a paused one dies too
      stop_pid KILL "$(cat "$f")" a3pd
    done
    for i in 0 1; do stop_pid KILL "$(cat "$run/patroni-pg$i.pid" 2>/dev/null)" patroni; done
    for i in 0 1; do stop_pid QUIT "$(head -1 "$run/pg$i/postmaster.pid" 2>/dev/null)" postgres; done
    stop_pid TERM "$(cat "$run/etcd.pid" 2>/dev/null)" etcd
    rm -f "$last"
    rm -rf "$run"
    ;;
  primary) primary ;;
  conninfo) conninfo ;;
  kill-primary)
    i=$(primary) || { echo "cluster: no primary to kill" >&2; exit 1; }
    pm=$(head -1 "$run/pg$i/postmaster.pid")
    # Stopped first, so that it forks no backend between the listing of its children and the
    # kill (one left alive would hold its shared memory, as no dead machine's process does).
    kill -STOP "$pm"
    mapfile -t backends < <(pgrep -P "$pm" || true)
    kill -9 "$(cat "$run/patroni-pg$i.pid")" "$pm" "${backends[@]}" 2>/dev/null || true
    rm -f "$run/patroni-pg$i.pid"
    echo "$i"
    ;;
  start-node) start_node "${2:?which node}" ;;
  wait-sync) wait_for 60 "a synchronous standby" some_sync ;;
  *)
    sed -n '2,16p' "$0" >&2
    exit 2
    ;;
esac
