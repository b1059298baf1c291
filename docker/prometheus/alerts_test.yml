# Unit tests of alerts.yml: `promtool test rules docker/prometheus/alerts_test.yml`.
rule_files: [alerts.yml]
evaluation_interval: 1m
tests:
  - interval: 1m
    input_series:
      - series: 'up{job="a3p", instance="a3p:7433"}'
        values: '1 1 0 0 0 0'
      - series: 'a3p_http_requests_total{instance="a3p:7433", route="/v1/robots/{robot}/tasks/{task}/decision", method="GET", status="200"}'
        values: '0+100x20'
      - series: 'a3p_http_requests_total{instance="a3p:7433", route="/v1/robots/{robot}/tasks/{task}/decision", method="GET", status="503"}'
        values: '0+5x20'
      - series: 'a3p_drift_events_total{instance="a3p:7433"}'
        values: '0 0 0 1 1 1'
      - series: 'a3p_snapshot_failures_total{instance="a3p:7433"}'
        values: '0x20'
      - series: 'a3p_database_reconnects_total{instance="a3p:7433"}'
        values: '0 0 1 1 1 1'
      - series: 'a3p_cluster_leases_lost_total{instance="a3p:7433"}'
        values: '0 0 0 2 2 2'
    alert_rule_test:
      - eval_time: 2m
        alertname: A3pDown
        exp_alerts: []
      - eval_time: 4m
        alertname: A3pDown
        exp_alerts:
          - exp_labels: {severity: critical, job: a3p, instance: "a3p:7433"}
            exp_annotations:
              summary: "a3pd a3p:7433 is not answering /metrics"
              description: "Robots fall back to their default approaches and queue their outcomes. Check the process, its log and GET /readyz."
      - eval_time: 15m
        alertname: A3pServerErrors
        exp_alerts:
          - exp_labels: {severity: warning, instance: "a3p:7433"}
            exp_annotations:
              summary: "a3pd a3p:7433: 4.762% of requests answered 5xx"
              description: "503: queries over --query-budget or the connection limit; 500: see the daemon's log."
      - eval_time: 4m
        alertname: A3pDriftDetected
        exp_alerts:
          - exp_labels: {severity: info, instance: "a3p:7433"}
            exp_annotations:
              summary: "a3pd a3p:7433: a pair's durations changed"
              description: "The dashboard's fleet view flags the task; its events say which pair and how."
      - eval_time: 15m
        alertname: A3pSnapshotFailures
        exp_alerts: []
      - eval_time: 3m
        alertname: A3pDatabaseReconnects
        exp_alerts:
          - exp_labels: {severity: info, instance: "a3p:7433"}
            exp_annotations:
              summary: "a3pd a3p:7433 lost its database session and opened it again"
              description: "A PostgreSQL failover or restart, or a flaky link: writes were refused with 503 meanwhile. Several in a row: check the network and Patroni's log (docs/ops.md, \"Running a cluster\")."
      - eval_time: 2m
        alertname: A3pClusterLeasesLost
        exp_alerts: []
      - eval_time: 4m
        alertname: A3pClusterLeasesLost
        exp_alerts:
          - exp_labels: {severity: warning, instance: "a3p:7433"}
            exp_annotations:
              summary: "a3pd node a3p:7433 lost task leases it held"
              description: "It could not renew them in time (paused, overloaded, or cut off from the database), and other nodes took its tasks over. Nothing acknowledged is lost; check the node's CPU, pauses and its link to the database."
  - interval: 1m
    input_series:
      # Commits of ~0.5 s for 20 minutes: all in the (0.25, 0.5] bucket.
      - series: 'a3p_commit_duration_seconds_bucket{instance="a3p:7433", le="0.25"}'
        values: '0x20'
      - series: 'a3p_commit_duration_seconds_bucket{instance="a3p:7433", le="0.5"}'
        values: '0+60x20'
      - series: 'a3p_commit_duration_seconds_bucket{instance="a3p:7433", le="+Inf"}'
        values: '0+60x20'
    alert_rule_test:
      - eval_time: 20m
        alertname: A3pCommitLatencyHigh
        exp_alerts:
          - exp_labels: {severity: warning, instance: "a3p:7433"}
            exp_annotations:
              summary: "a3pd a3p:7433: 99 % of commits take over 250 ms"
              description: "Acknowledgements wait for the commit: the disk is slow or full (--durability full fsyncs every group)."
