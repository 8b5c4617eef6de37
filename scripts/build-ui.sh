#!/usr/bin/env bash
# Build the browser UI (served by the API at /ui) from ui/ into app/ui_dist: its JavaScript
# dependencies (three.js, vite) come from the npm registry through ui/package-lock.json
# (npm ci); nothing is loaded from a CDN at run time. Skipped when the sources are unchanged
# since the last build (a digest of them is kept in app/ui_dist/.sources).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v npm >/dev/null 2>&1 || ! command -v node >/dev/null 2>&1; then
  echo "error: npm / Node.js not found: the browser UI (/ui) cannot be built." >&2
  echo "       Install Node.js 20.19+ with npm and run scripts/build-ui.sh again" >&2
  echo "       (DISASM_SKIP_UI=1 sets up everything else; /ui then answers 503 'ui-not-built')." >&2
  exit 1
fi
if ! node -e 'const [a,b]=process.versions.node.split(".").map(Number); process.exit(a>20||(a===20&&b>=19)?0:1)'; then
  echo "error: Node.js $(node --version) is too old to build the UI (vite needs 20.19+)." >&2
  exit 1
fi
digest=$(cat ui/package.json ui/package-lock.json ui/vite.config.js ui/index.html ui/src/* | sha256sum | cut -d' ' -f1)
if [ -f app/ui_dist/index.html ] && [ "$(cat app/ui_dist/.sources 2>/dev/null)" = "$digest" ]; then
  exit 0
fi
(cd ui && npm ci --no-audit --no-fund --loglevel=error && npm run --silent build)
echo "$digest" > app/ui_dist/.sources
echo "built the browser UI into app/ui_dist"
