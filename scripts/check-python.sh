#!/usr/bin/env bash
# The Python client (clients/python): installed with pip into a fresh virtual environment, with
# no package index (what a robot without PyPI does), then its pytest suite against this build's
# a3pd, after mypy --strict. Debian's python3 with python3-venv, python3-pytest and python3-mypy
# (scripts/setup.sh installs them).
set -euo pipefail
cd "$(dirname "$0")/.."
python=/usr/bin/python3
[ -x "$python" ] || python=python3
build=${A3P_BUILD_DIR:-$PWD/build}  # whose a3pd, and where the venv goes
venv=$build/python-venv
rm -rf "$venv"
"$python" -m venv --system-site-packages "$venv"  # pytest comes from Debian's python3-pytest
"$venv/bin/pip" install --no-index --quiet ./clients/python
"$venv/bin/python" -c 'import a3p, sys; print("a3p", a3p.__version__, "on Python", sys.version.split()[0])'
# Typed: the package passes mypy --strict, as Python 3.9 code (Debian's python3-mypy).
"$python" -m mypy --strict --python-version 3.9 --no-error-summary --cache-dir "$build/mypy-cache" \
  clients/python/src/a3p
echo "mypy --strict (Python 3.9): no issue"
# The tests import the installed package, not the source tree.
cd clients/python
A3P_DAEMON="${A3P_DAEMON:-$build/bin/a3pd}" exec "$venv/bin/python" -m pytest -q -p no:cacheprovider tests
