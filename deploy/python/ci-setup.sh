#!/usr/bin/env bash
# Makes the Python venv that tests/api.rs runs the example client (docs/examples/python/walk.py)
# in: grpcio and grpcio-tools (which generates the stubs from proto/ at run time), from PyPI,
# at pinned versions. .ci/run calls it before the tests; run it by hand to run tests/api.rs's
# Python test here. Done once: a venv that already has both is left as it is.
#
#   deploy/python/ci-setup.sh        (the venv: $TROT_PYTHON_VENV, by default
#                                     ${XDG_CACHE_HOME:-~/.cache}/trot/python-venv)
set -euo pipefail
venv=${TROT_PYTHON_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/trot/python-venv}
"$(dirname "$0")/pinned-venv.sh" "$venv" grpcio==1.85.1 grpcio-tools==1.85.1
