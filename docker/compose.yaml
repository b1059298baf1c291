# a3pd behind a TLS edge, with Prometheus on request (docs/ops.md, "Deploying"):
#
#   mkdir -p docker/secrets && cd docker/secrets
#   head -c 32 /dev/urandom | base64 > admin.token      # your admin token
#   head -c 32 /dev/urandom | base64 > reader.token     # Prometheus' (and dashboards')
#   openssl req -x509 -newkey rsa:2048 -nodes -days 365 -subj /CN=robots.lab \
#     -addext subjectAltName=DNS:robots.lab -keyout tls.key -out tls.crt   # or your CA's
#   chmod 644 *      # read by the containers' users (a3pd: 10433, nginx: www-data)
#   cd .. && docker compose -p a3p up -d --build                      # + --profile monitoring
#   curl --cacert secrets/tls.crt --resolve robots.lab:8443:127.0.0.1 https://robots.lab:8443/readyz
#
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
