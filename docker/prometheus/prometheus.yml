# Prometheus scraping a3pd with the alert rules (docker/compose.yaml's "monitoring" profile
# mounts this folder at /etc/prometheus). A daemon with tokens needs a reader token for /metrics:
# compose gives it as the a3p_reader_token secret, which a3pd adopts (A3P_TOKEN_FILE).
global:
  scrape_interval: 15s
  evaluation_interval: 15s
rule_files: [alerts.yml]
scrape_configs:
  - job_name: a3p
    metrics_path: /metrics
    authorization:
      type: Bearer
      credentials_file: /run/secrets/a3p_reader_token
    static_configs:
      - targets: ['a3pd:7433']
