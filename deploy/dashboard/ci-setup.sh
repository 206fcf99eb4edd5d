#!/usr/bin/env bash
# Headless Chromium and its WebDriver for tests/dashboard.rs (and .ci/run): Debian's chromium
# and chromium-driver, installed if missing. Run as root. The test starts chromedriver itself
# on a free port and chromium with --headless --no-sandbox (needed as root).
#
#   deploy/dashboard/ci-setup.sh
set -euo pipefail

say() { echo "dashboard ci-setup: $*" >&2; }

if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then
    say "chromium and chromedriver are installed: $(chromium --version 2>/dev/null | tail -n1)"
    exit 0
fi
say "installing chromium and chromium-driver"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq chromium chromium-driver >/dev/null
say "installed: $(chromium --version 2>/dev/null | tail -n1)"
