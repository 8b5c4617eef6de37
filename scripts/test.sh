#!/usr/bin/env bash
# The project's test command (README): set up the venv, make sure PostgreSQL and Redis
# are available, run lint + type checks and the whole test suite (unit and integration).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
bash scripts/ensure-services.sh
bash scripts/ensure-browser.sh
. .venv/bin/activate
ruff check .
ruff format --check .
mypy planning_core disasm_cli disasm_client app worker
python -m pytest -q -p no:cacheprovider --durations=15 "$@"
