# Prometheus alert rules for a3pd (docs/ops.md, "Monitoring"). Checked by `promtool check rules`
# and unit-tested by `promtool test rules alerts_test.yml` (ctest Ops.prometheusRules).
groups:
  - name: a3p
    rules:
      - alert: A3pDown
        expr: up{job="a3p"} == 0
        for: 1m
        labels: {severity: critical}
        annotations:
          summary: "a3pd {{ $labels.instance }} is not answering /metrics"
          description: "Robots fall back to their default approaches and queue their outcomes. Check the process, its log and GET /readyz."
      - alert: A3pCommitLatencyHigh
        expr: histogram_quantile(0.99, sum by (instance, le) (rate(a3p_commit_duration_seconds_bucket[5m]))) > 0.25
        for: 10m
        labels: {severity: warning}
        annotations:
          summary: "a3pd {{ $labels.instance }}: 99 % of commits take over 250 ms"
          description: "Acknowledgements wait for the commit: the disk is slow or full (--durability full fsyncs every group)."
      - alert: A3pServerErrors
        expr: |
          sum by (instance) (rate(a3p_http_requests_total{status=~"5.."}[5m]))
            / sum by (instance) (rate(a3p_http_requests_total[5m])) > 0.01
        for: 5m
        labels: {severity: warning}
        annotations:
          summary: "a3pd {{ $labels.instance }}: {{ $value | humanizePercentage }} of requests answered 5xx"
          description: "503: queries over --query-budget or the connection limit; 500: see the daemon's log."
      - alert: A3pDriftDetected
        expr: increase(a3p_drift_events_total[15m]) > 0
        labels: {severity: info}
        annotations:
          summary: "a3pd {{ $labels.instance }}: a pair's durations changed"
          description: "The dashboard's fleet view flags the task; its events say which pair and how."
      - alert: A3pSnapshotFailures
        expr: increase(a3p_snapshot_failures_total[30m]) > 0
        labels: {severity: warning}
        annotations:
          summary: "a3pd {{ $labels.instance }} could not write snapshots"
          description: "Nothing is lost (the log is complete), but start-up replays more of it. Check free disk space."
      - alert: A3pDatabaseReconnects
        expr: increase(a3p_database_reconnects_total[15m]) > 0
        labels: {severity: info}
        annotations:
          summary: "a3pd {{ $labels.instance }} lost its database session and opened it again"
          description: "A PostgreSQL failover or restart, or a flaky link: writes were refused with 503 meanwhile. Several in a row: check the network and Patroni's log (docs/ops.md, \"Running a cluster\")."
      - alert: A3pClusterLeasesLost
        expr: increase(a3p_cluster_leases_lost_total[15m]) > 0
        labels: {severity: warning}
        annotations:
          summary: "a3pd node {{ $labels.instance }} lost task leases it held"
          description: "It could not renew them in time (paused, overloaded, or cut off from the database), and other nodes took its tasks over. Nothing acknowledged is lost; check the node's CPU, pauses and its link to the database."
