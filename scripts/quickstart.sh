#!/usr/bin/env bash
# The README's main job: set up the venv, generate the bundled 74-part sample product
# (a condenser unit, target: its motor) and plan it end to end with the default cell.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
. .venv/bin/activate
disasm plan sample:condenser --out out/condenser "$@"
