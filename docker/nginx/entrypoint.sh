#!/bin/sh
# Fills the edge's configuration from the environment and runs nginx in the foreground.
set -eu
upstream="${A3P_UPSTREAM:-a3pd:7433}"
listen="${A3P_EDGE_LISTEN:-8443}"
# Host names, addresses and ports only: nothing that could end a directive.
case "$upstream$listen" in
  *[!A-Za-z0-9.:_\[\]-]*) echo "edge: A3P_UPSTREAM / A3P_EDGE_LISTEN: only HOST:PORT, got '$upstream' '$listen'" >&2; exit 2 ;;
esac
for f in /run/secrets/tls_cert /run/secrets/tls_key; do
  [ -r "$f" ] || { echo "edge: cannot read $f (the tls_cert and tls_key secrets; docs/ops.md, \"Deploying\")" >&2; exit 2; }
done
sed -e "s|@UPSTREAM@|$upstream|" -e "s|@LISTEN@|$listen|" /etc/nginx/a3p.conf.template > /tmp/nginx.conf
exec nginx -e stderr -c /tmp/nginx.conf -g 'daemon off;'
