#!/usr/bin/env bash
# Installs the Debian 12 packages a3p builds and tests with, when any is missing. Idempotent and
# quiet when everything is there. Needs root or sudo only when it has something to install.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libgtest-dev libgmock-dev libbenchmark-dev
  libboost-dev libeigen3-dev nlohmann-json3-dev libsimdjson-dev
  libsqlite3-dev libcpp-httplib-dev libcli11-dev libssl-dev openssl libyaml-cpp-dev zlib1g-dev
  clang clang-format libclang-rt-14-dev
  gnuplot-nox prometheus python3-pytest python3-venv python3-mypy
  nginx-light
  chromium
  # The PostgreSQL store (libpq) and the throw-away servers its tests start (tests/pg_server.h).
  libpq-dev postgresql-15
  # The cluster fault test (scripts/cluster-test.sh): Patroni and etcd keep a replicated
  # PostgreSQL's primary; the packages' own services stay stopped (policy-rc.d, below).
  patroni etcd-server etcd-client
)

# The schema checks of the integration tests run Ajv on Node.js; Debian's nodejs will do when the
# machine has no node of its own.
command -v node >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done
install_node_modules() {
  # Pinned by their package-lock.json: Ajv for tests/schema; redocly, spectral, prism,
  # openapi-typescript and tsc for tests/api (scripts/check-api.sh); the dashboard's.
  local root
  root="$(cd "$(dirname "$0")/.." && pwd)"
  if [ ! -d "$root/tests/schema/node_modules/ajv" ]; then
    echo "setup: installing the schema checker's npm packages" >&2
    (cd "$root/tests/schema" && npm ci --no-audit --no-fund --silent >/dev/null)
  fi
  if [ ! -d "$root/tests/api/node_modules/@stoplight/prism-cli" ]; then
    echo "setup: installing the API tools' npm packages" >&2
    (cd "$root/tests/api" && npm ci --no-audit --no-fund --silent >/dev/null)
  fi
  # esbuild, uPlot and tsc for the dashboard a3pd embeds; playwright-core for its browser test.
  if [ ! -d "$root/clients/dashboard/node_modules/uplot" ]; then
    echo "setup: installing the dashboard's npm packages" >&2
    (cd "$root/clients/dashboard" && npm ci --no-audit --no-fund --silent >/dev/null)
  fi
  if [ ! -d "$root/tests/dashboard/node_modules/playwright-core" ]; then
    echo "setup: installing the browser test's npm packages" >&2
    (cd "$root/tests/dashboard" && npm ci --no-audit --no-fund --silent >/dev/null)
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  install_node_modules
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
sudo=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
# A package's service (nginx's, the bench's second baseline) is not started by its install:
# a3p's benches start their own on a free port. policy-rc.d is Debian's way to say so.
policy=/usr/sbin/policy-rc.d
if [ ! -e "$policy" ]; then
  printf '#!/bin/sh\nexit 101\n' | "${sudo[@]}" tee "$policy" >/dev/null
  "${sudo[@]}" chmod +x "$policy"
  trap '"${sudo[@]}" rm -f "$policy"' EXIT
fi
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
install_node_modules
