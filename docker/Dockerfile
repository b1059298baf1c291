# a3pd in a container: Debian 12, built from this repository, serving on 0.0.0.0:7433 with its
# database on the /data volume. Off loopback a3pd needs a token (docs/ops.md, "Securing a3pd"):
#   docker build -f docker/Dockerfile -t a3p .
#   head -c 32 /dev/urandom | base64 > admin.token
#   docker run -p 127.0.0.1:7433:7433 -v a3p-data:/data -v $PWD/admin.token:/run/a3p/admin.token:ro \
#     -e A3P_ADMIN_TOKEN_FILE=/run/a3p/admin.token a3p
FROM debian:12 AS build
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      build-essential cmake pkg-config libboost-dev libeigen3-dev nlohmann-json3-dev \
      libsqlite3-dev libcpp-httplib-dev libcli11-dev libssl-dev libyaml-cpp-dev zlib1g-dev libgtest-dev libbenchmark-dev \
      nodejs npm \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DA3P_BUILD_TESTS=OFF -DA3P_BUILD_BENCH=OFF \
    && cmake --build /build -j"$(nproc)" --target a3pd a3p a3p-corridor

FROM debian:12-slim
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libsqlite3-0 libcpp-httplib0.11 libssl3 curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --home /data a3p && mkdir -p /data && chown a3p /data
COPY --from=build /build/bin/a3pd /build/bin/a3p /build/bin/a3p-corridor /usr/local/bin/
COPY --from=build /src/domains /usr/local/share/a3p/domains
USER a3p
VOLUME /data
EXPOSE 7433
ENV A3P_LISTEN=0.0.0.0:7433 A3P_DB=/data/a3p.db A3P_DOMAINS=/usr/local/share/a3p/domains
HEALTHCHECK --interval=10s --timeout=3s CMD curl -fsS http://127.0.0.1:7433/readyz || exit 1
# The dashboard (clients/dashboard) is bundled by npm's esbuild at build time (nodejs, npm above)
# and embedded in a3pd; nothing of it is fetched at run time.
# SIGTERM (docker stop) stops a3pd cleanly: in-flight requests finish, snapshots are written.
ENTRYPOINT ["/usr/local/bin/a3pd"]
