# Prometheus scraping a3pd with the alert rules (docker/compose.yaml mounts this folder).
# A daemon with tokens needs a reader token for /metrics: put it in the file named below.
global:
  scrape_interval: 15s
  evaluation_interval: 15s
rule_files: [alerts.yml]
scrape_configs:
  - job_name: a3p
    metrics_path: /metrics
    authorization:
      type: Bearer
      credentials_file: /etc/prometheus/a3p-reader.token
    static_configs:
      - targets: ['a3p:7433']
