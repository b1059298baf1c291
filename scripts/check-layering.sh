#!/usr/bin/env bash
# Dependencies point one way (docs/architecture.md): server -> storage -> core -> include/a3p;
# clients talk HTTP only (include/a3p and clients/). Fails on any #include that points back.
set -euo pipefail
cd "$(dirname "$0")/.."
allowed() {  # layer -> the include prefixes it may use
  case "$1" in
    core) echo "core/ a3p/" ;;
    storage) echo "storage/ core/ a3p/" ;;
    server) echo "server/ storage/ core/ schemas/ a3p/" ;;
    clients) echo "clients/ a3p/" ;;
    include) echo "a3p/" ;;
  esac
}
status=0
for layer in core storage server clients include; do
  ok=$(allowed "$layer")
  while IFS=: read -r file line text; do
    inc=$(sed -E 's/.*#include "([^"]+)".*/\1/' <<<"$text")
    pass=0
    for p in $ok; do [[ "$inc" == "$p"* ]] && pass=1; done
    if [ "$pass" -eq 0 ]; then
      echo "$file:$line: $layer/ includes \"$inc\"" >&2
      status=1
    fi
  done < <(git grep -n '#include "' -- "$layer/" || true)
done
[ "$status" -eq 0 ] && echo "includes point one way"
exit "$status"
