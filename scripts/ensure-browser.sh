#!/usr/bin/env bash
# Make sure the headless browser of the UI test exists: Debian's chromium (+ chromium-driver),
# installed from Debian's packages when missing (needs root), like ensure-services.sh does for
# PostgreSQL and Redis. Playwright drives this system chromium; no browser is downloaded.
set -euo pipefail
if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null 2>&1; then
  echo "missing chromium / chromium-driver: install them (apt-get install chromium chromium-driver) or run as root" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq chromium chromium-driver >/dev/null
echo "installed $(chromium --version 2>/dev/null | head -n 1)"
