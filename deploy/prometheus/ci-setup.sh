#!/usr/bin/env bash
# Debian's Prometheus server, for tests/prometheus.rs (and .ci/run): installed if missing. The
# test starts its own server (a temporary config and storage folder, a loopback port) and
# stops it; the package's own service is neither needed nor started here. Run as root.
#
#   deploy/prometheus/ci-setup.sh
set -euo pipefail

say() { echo "prometheus ci-setup: $*" >&2; }

if command -v prometheus >/dev/null 2>&1; then
    say "$(prometheus --version 2>&1 | head -n1)"
    exit 0
fi
say "installing Debian's prometheus package"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
# The package's maintainer script starts its service where systemd runs; in a container it
# may fail after the binary is unpacked, which is all the test needs.
apt-get install -y -qq --no-install-recommends prometheus >/dev/null || true
if ! command -v prometheus >/dev/null 2>&1; then
    say "prometheus is still missing after apt-get install"
    exit 1
fi
say "$(prometheus --version 2>&1 | head -n1)"
