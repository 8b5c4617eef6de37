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
# Byte-compile the project's own modules: where PYTHONDONTWRITEBYTECODE=1 (as on CI) Python
# never writes them and every command recompiled ~1,500 code objects (~0.5 s); it still reads them.
.venv/bin/python -m compileall -q -j 0 planning_core app worker disasm_cli disasm_client >/dev/null
# Compile the numba kernels into their cache now (about 30 s of CPU, once per checkout and
# whenever a kernel module changes), so the first plan does not pay for it.
kstamp=.venv/.disasm-kernels-compiled
kernels=$(grep -rl --include='*.py' 'from planning_core.jit import' planning_core || true)
if [ -n "$kernels" ] && { [ ! -f "$kstamp" ] || [ -n "$(find $kernels -newer "$kstamp")" ]; }; then
  tmp=$(mktemp -d)
  if ! log=$(.venv/bin/python -m disasm_cli.main plan sample:fig3 --out "$tmp" 2>&1); then
    echo "$log" >&2
    echo "bootstrap: compiling the kernels (disasm plan sample:fig3) failed" >&2
    exit 1
  fi
  rm -rf "$tmp"
  touch "$kstamp"
fi
# The browser UI at /ui (needs npm; DISASM_SKIP_UI=1 leaves it out, /ui then says so).
if [ "${DISASM_SKIP_UI:-0}" = "1" ]; then
  echo "DISASM_SKIP_UI=1: the browser UI (/ui) is not built" >&2
else
  bash scripts/build-ui.sh
fi
