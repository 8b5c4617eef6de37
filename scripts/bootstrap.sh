#!/usr/bin/env bash
# Create (or reuse) the project's virtual environment in .venv and install disasm with its
# pinned dependencies. Idempotent: a second run only re-checks the install.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
if ! "$PY" -c 'import sys; sys.exit(0 if (3, 11) <= sys.version_info[:2] < (3, 13) else 1)'; then
  echo "disasm needs Python 3.11 or 3.12 (found: $("$PY" --version 2>&1)); set PYTHON=..." >&2
  exit 1
fi
if [ ! -x .venv/bin/python ]; then
  if ! "$PY" -m venv .venv 2>/dev/null; then
    # Debian ships venv/ensurepip separately: install it when we may, then retry.
    rm -rf .venv
    if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
      ver=$("$PY" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
      DEBIAN_FRONTEND=noninteractive apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "python${ver}-venv" >/dev/null
    fi
    "$PY" -m venv .venv
  fi
fi
stamp=.venv/.disasm-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  .venv/bin/python -m pip install --quiet --disable-pip-version-check --upgrade pip
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
  touch "$stamp"
fi
# The browser UI at /ui (needs npm; DISASM_SKIP_UI=1 leaves it out, /ui then says so).
if [ "${DISASM_SKIP_UI:-0}" = "1" ]; then
  echo "DISASM_SKIP_UI=1: the browser UI (/ui) is not built" >&2
else
  bash scripts/build-ui.sh
fi
