# a3pd behind a TLS edge, with Prometheus on request: docs/ops.md, "Deploying", has the commands
# (run at the repository's root: the secrets, `docker compose -f docker/compose.yaml -p a3p up -d
# --build --wait`, backup and restore), and the container test runs them as written.
#
# Secrets are files in ./secrets (or $A3P_SECRETS), group 10433, mode 640: a3pd runs in that
# group and the edge and Prometheus are added to it (group_add), so no key is world-readable.
# Published on 127.0.0.1:8443 unless A3P_EDGE_BIND says otherwise (0.0.0.0 for the network);
# a3pd itself is not published: clients reach it through the edge only. podman: docker-compose
# against podman's socket (docs/ops.md). scripts/compose-test.sh brings this file up.
services:
  a3pd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: a3p:local
    environment:
      A3P_LISTEN: 0.0.0.0:7433
      A3P_ADMIN_TOKEN_FILE: /run/secrets/a3p_admin_token
      A3P_TOKEN_FILE: reader=/run/secrets/a3p_reader_token
      # Behind the edge every client has the edge's address: the edge limits per client.
      A3P_MAX_CONNECTIONS_PER_CLIENT: "0"
      A3P_DURABILITY: ${A3P_DURABILITY:-normal}
    secrets: [a3p_admin_token, a3p_reader_token]
    volumes:
      - a3p-data:/data
    read_only: true
    tmpfs: [/tmp]  # the address file of the health probe, staged imports
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped
    stop_grace_period: 30s
    # The image's HEALTHCHECK (a3p health) tells the edge when to start.

  edge:
    build:
      context: ..
      dockerfile: docker/nginx/Dockerfile
    image: a3p-edge:local
    environment:
      A3P_UPSTREAM: a3pd:7433
      A3P_EDGE_LISTEN: "8443"
    ports:
      - "${A3P_EDGE_BIND:-127.0.0.1}:${A3P_EDGE_PORT:-8443}:8443"
    secrets: [tls_cert, tls_key]
    group_add: ["10433"]  # reads the secrets (group 10433, mode 640)
    depends_on:
      a3pd:
        condition: service_healthy
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped

  prometheus:
    profiles: [monitoring]
    build:
      context: ..
      dockerfile: docker/prometheus/Dockerfile
    image: a3p-prometheus:local
    volumes:
      - ./prometheus:/etc/prometheus:ro
      - prometheus-data:/prometheus
    secrets: [a3p_reader_token]
    group_add: ["10433"]
    ports:
      - "127.0.0.1:${A3P_PROMETHEUS_PORT:-9090}:9090"
    depends_on:
      a3pd:
        condition: service_healthy
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped

secrets:
  a3p_admin_token:
    file: ${A3P_SECRETS:-./secrets}/admin.token
  a3p_reader_token:
    file: ${A3P_SECRETS:-./secrets}/reader.token
  tls_cert:
    file: ${A3P_SECRETS:-./secrets}/tls.crt
  tls_key:
    file: ${A3P_SECRETS:-./secrets}/tls.key

volumes:
  a3p-data:
  prometheus-data:
