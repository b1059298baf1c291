# The TLS edge of docker/compose.yaml: Debian's nginx (1.22), as www-data, on a read-only root.
ARG DEBIAN=12.11
FROM debian:${DEBIAN}-slim
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends nginx-light \
    && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt /var/log/dpkg.log \
    && rm -f /etc/nginx/sites-enabled/default
COPY docker/nginx/a3p.conf.template /etc/nginx/a3p.conf.template
COPY docker/nginx/entrypoint.sh /usr/local/bin/edge-entrypoint
USER www-data
EXPOSE 8443
# SIGQUIT: nginx finishes the requests it has, then exits.
STOPSIGNAL SIGQUIT
ENTRYPOINT ["/usr/local/bin/edge-entrypoint"]
