# a3pd in a container (docs/ops.md, "Deploying"): Debian 12, built from this repository, a3pd as
# the fixed non-root user a3p (UID 10433, GID 10433) serving 0.0.0.0:7433 in the container, its
# database on the /data volume. Off loopback a3pd needs a token, read from a file (a secret):
#   docker build -f docker/Dockerfile -t a3p .      (podman: add --format docker, for HEALTHCHECK)
#   head -c 32 /dev/urandom | base64 > admin.token
#   docker run -d --name a3pd -p 127.0.0.1:7433:7433 -v a3p-data:/data \
#     -v "$PWD/admin.token:/run/secrets/a3p_admin_token:ro" \
#     -e A3P_ADMIN_TOKEN_FILE=/run/secrets/a3p_admin_token a3p
# Publish on 127.0.0.1 as above for local use; for the network put the TLS edge of
# docker/compose.yaml in front. Every a3pd flag is also an A3P_* variable (docs/ops.md).
#
# The base images are pinned by Debian point release (where a registry is reachable, pin them
# by digest too: --build-arg DEBIAN=12.11@sha256:...). scripts/container-test.sh builds and runs
# this file, making the bases with debootstrap where no registry is reachable.
ARG DEBIAN=12.11

FROM debian:${DEBIAN} AS build
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      build-essential cmake pkg-config libboost-dev libeigen3-dev nlohmann-json3-dev libsimdjson-dev \
      libsqlite3-dev libcpp-httplib-dev libcli11-dev libssl-dev libyaml-cpp-dev zlib1g-dev \
      libpq-dev nodejs npm ca-certificates \
    && apt-get clean && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# The dashboard (clients/dashboard) is bundled by esbuild from npm here (package-lock.json) and
# embedded in a3pd; nothing of it is fetched at run time. Behind a TLS-inspecting proxy, give npm
# its CA: --secret id=ca_bundle,src=/etc/ssl/certs/ca-certificates.crt (used only for this step).
RUN --mount=type=secret,id=ca_bundle \
    if [ -s /run/secrets/ca_bundle ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca_bundle; fi \
    && cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DA3P_BUILD_TESTS=OFF -DA3P_BUILD_BENCH=OFF \
    && cmake --build /build -j"$(nproc)" --target a3pd a3p a3p-corridor \
    && strip /build/bin/a3pd /build/bin/a3p /build/bin/a3p-corridor

FROM debian:${DEBIAN}-slim
# The fixed user, and /data owned by it with group 0 and group-writable (setgid: files made in it
# keep group 0), so that `--user ANY_UID` (whose group is 0) can use a fresh volume too.
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libsqlite3-0 libcpp-httplib0.11 libssl3 libsimdjson14 libpq5 \
    && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt /var/log/dpkg.log \
    && groupadd --gid 10433 a3p \
    && useradd --uid 10433 --gid 10433 --home-dir /data --no-create-home --shell /usr/sbin/nologin a3p \
    && mkdir -p /data && chown 10433:0 /data && chmod 2775 /data
COPY --from=build /build/bin/a3pd /build/bin/a3p /build/bin/a3p-corridor /usr/local/bin/
COPY --from=build /src/domains /usr/local/share/a3p/domains
USER 10433:10433
WORKDIR /data
VOLUME /data
EXPOSE 7433
# A3P_ADDRESS_FILE: a3pd writes the URL it serves on there once listening, and `a3p health`
# reads it, so the probe follows --listen / A3P_LISTEN / a config file, and TLS.
ENV A3P_LISTEN=0.0.0.0:7433 A3P_DB=/data/a3p.db A3P_ADDRESS_FILE=/tmp/a3pd.url \
    A3P_DOMAINS=/usr/local/share/a3p/domains
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD ["/usr/local/bin/a3p", "health", "--timeout", "3"]
# docker stop sends SIGTERM: in-flight requests finish, the writer drains, snapshots are written.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/a3pd"]
