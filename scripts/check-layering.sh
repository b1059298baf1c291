#!/usr/bin/env bash
# Dependencies point one way (docs/architecture.md): server -> storage -> core -> include/a3p;
# clients talk HTTP only (include/a3p and clients/). Inside a layer its rooms (folders) point one
# way too, and two libraries stay behind walls: nlohmann_json in the codecs, cpp-httplib in the
# connections. Fails on any #include that points the wrong way, naming the file, the line and
# the rule.
#
#   scripts/check-layering.sh            checks the repository's tracked files
#   scripts/check-layering.sh --self-test  also shows that a wrong include is caught
set -euo pipefail
cd "$(dirname "$0")/.."

# A room -> the include prefixes it may use. Order, lowest first:
#   core; storage; server: service < wire < http, net (beside wire, knows no API) < daemon;
#   clients: client, sim < tools.
allowed() {
  case "$1" in
    core) echo "core/ a3p/" ;;
    storage) echo "storage/ core/ a3p/" ;;
    server/service) echo "server/service/ storage/ core/ a3p/" ;;
    server/wire) echo "server/wire/ server/service/ storage/ core/ a3p/" ;;
    server/net) echo "server/net/ a3p/" ;;
    server/http) echo "server/http/ server/net/ server/wire/ server/service/ storage/ core/ schemas/ a3p/" ;;
    server/daemon) echo "server/ storage/ core/ a3p/" ;;
    clients/client) echo "clients/client/ a3p/" ;;
    clients/sim) echo "clients/sim/ a3p/" ;;
    clients/tools) echo "clients/tools/ clients/client/ clients/sim/ a3p/" ;;
    include) echo "a3p/" ;;
  esac
}
rooms="core storage server/service server/wire server/net server/http server/daemon
       clients/client clients/sim clients/tools include"

# Walls inside the server: an include (an extended regex) and the files that may use it (shell
# patterns).
#  - nlohmann_json: the API's JSON codec (server/wire), the stored form of a task definition,
#    and a3pd's config file; handlers, the service and the transport see typed values only.
#  - cpp-httplib and the connections (server/net): the transport itself and the one file that
#    adapts its requests to the handlers' (server/http/http_server.*); handlers see
#    server/http/exchange.h, never a transport type.
#  - simdjson: the outcome bodies' fast path (server/wire/simd_outcomes.cc) only.
#  - libpq: the PostgreSQL connection (storage/pg_conn.*) and the tests' throw-away server.
walls="nlohmann httplib net simdjson libpq"
wall_include() {
  case "$1" in
    nlohmann) echo '#include <nlohmann/' ;;
    httplib) echo '#include <httplib\.h>' ;;
    net) echo '#include "server/net/' ;;
    simdjson) echo '#include <simdjson' ;;
    libpq) echo '#include <libpq' ;;
  esac
}
wall_files() {
  case "$1" in
    nlohmann) echo "server/wire/* server/service/definition_codec.cc server/daemon/config.cc" ;;
    httplib|net) echo "server/net/* server/http/http_server.* server/daemon/*" ;;
    simdjson) echo "server/wire/simd_outcomes.cc" ;;
    libpq) echo "storage/pg_conn.* tests/pg_server.cc bench/pg_baseline.cc" ;;
  esac
}

check_tree() {  # the tracked files of the work tree; prints violations, returns 1 if any
  local status=0 room ok file line text inc pass p
  for room in $rooms; do
    ok=$(allowed "$room")
    while IFS=: read -r file line text; do
      [[ "$file" == *_test.cc || "$file" == *_test.h ]] && [[ "$room" == server/* ]] && continue  # tests see the whole layer
      inc=$(sed -E 's/.*#include "([^"]+)".*/\1/' <<<"$text")
      [[ "$file" == *_test.cc || "$file" == *_test.h ]] && [[ "$inc" == tests/* ]] && continue  # and the test harnesses
      pass=0
      for p in $ok; do [[ "$inc" == "$p"* ]] && pass=1; done
      if [ "$pass" -eq 0 ]; then
        echo "$file:$line: $room/ may not include \"$inc\" (it may include: $ok)" >&2
        status=1
      fi
    done < <(git grep -n '#include "' -- "$room/" || true)
  done
  local wall pattern
  for wall in $walls; do
    while IFS=: read -r file line text; do
      [[ "$file" == *_test.cc || "$file" == *_test.h ]] && continue
      pass=0
      for pattern in $(wall_files "$wall"); do
        # shellcheck disable=SC2053  # the pattern is a glob on purpose
        [[ "$file" == $pattern ]] && pass=1
      done
      if [ "$pass" -eq 0 ]; then
        echo "$file:$line: ${text#\#include } is for $(wall_files "$wall") only" >&2
        status=1
      fi
    done < <(git grep -n -E "$(wall_include "$wall")" -- server/ storage/ core/ || true)
  done
  return "$status"
}

if [ "${1:-}" = "--self-test" ]; then
  # A deliberate wrong include (the service reaching up into the HTTP room) must be caught.
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  git ls-files -z | xargs -0 cp --parents -t "$tmp" 2>/dev/null || true
  (
    cd "$tmp"
    git init -q && git add -A >/dev/null
    sed -i '0,/#include "/s//#include "server\/http\/handlers.h"\n#include "/' server/service/service.cc
    git add -A >/dev/null
    if check_tree 2>"$tmp/out"; then
      echo "self-test: a wrong include was not caught" >&2
      exit 1
    fi
    grep -q 'server/service/service.cc.*server/http/handlers.h' "$tmp/out" || {
      echo "self-test: the wrong include was not named" >&2
      exit 1
    }
  )
  echo "self-test: an include from server/service into server/http is refused"
fi

check_tree && echo "includes point one way"
