#!/usr/bin/env bash
# eigenbody set-up and entry point on a fresh Debian or Ubuntu machine.
#
#   bash bootstrap.sh demo [eigenbody demo options]   # set up, then run the demo
#   bash bootstrap.sh test [pytest options]           # set up, then run the test suite
#
# Set-up (idempotent): the Debian packages for headless OpenGL (OSMesa) and
# Python venvs, a virtual environment in .venv, and this package with its
# test extra. Run as root or as a user with sudo.
set -euo pipefail
cd "$(dirname "$0")"

verb="${1:-}"
shift || true
case "$verb" in
  demo|test) ;;
  *) echo "usage: bash bootstrap.sh demo|test [options]" >&2; exit 2 ;;
esac

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

PY="${PYTHON:-python3}"
missing=()
for pkg in libosmesa6 libgl1 libxrender1; do
  dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
if ! command -v "$PY" >/dev/null 2>&1; then missing+=(python3 python3-venv python3-pip); fi
if command -v "$PY" >/dev/null 2>&1 && ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
  missing+=(python3-venv)
fi
if [ "${#missing[@]}" -gt 0 ]; then
  echo "== installing Debian packages: ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q "${missing[@]}"
fi

"$PY" - <<'PYCHECK'
import sys
if sys.version_info < (3, 11):
    sys.exit(f"eigenbody needs Python 3.11 or newer, found {sys.version.split()[0]}")
PYCHECK

if [ ! -x .venv/bin/python ]; then
  echo "== creating .venv"
  "$PY" -m venv .venv
fi
stamp=.venv/.eigenbody-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "== installing eigenbody and its test extra into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e ".[test]"
  touch "$stamp"
fi

export PYOPENGL_PLATFORM="${PYOPENGL_PLATFORM:-osmesa}"
case "$verb" in
  demo)
    # the demo writes its own folder; a re-run replaces it (pass --out to keep several)
    exec .venv/bin/eigenbody demo --out demo-output --overwrite "$@"
    ;;
  test)
    .venv/bin/ruff check .
    exec .venv/bin/python -m pytest -q "$@"
    ;;
esac
