#!/usr/bin/env bash
# Makes the Python venv that the tests driving Python run in: tests/api.rs's example client
# (docs/examples/python/walk.py: grpcio and grpcio-tools, which generates its stubs from proto/
# at run time), and tests/evaluators.rs's and tests/physical.rs's workers of the evaluator SDK
# (worker/python, with PyBullet and numpy for trot_evaluator.pybullet; tests/python's
# stand-in for hardware), from PyPI at pinned versions. .ci/run calls
# it before the tests; run it by hand to run those tests here. The pinned packages are
# installed once (a venv that has them all is left as it is); the SDK is installed again every
# time from this checkout, its stubs generated from this checkout's proto/ while it builds.
#
#   deploy/python/ci-setup.sh        (the venv: $TROT_PYTHON_VENV, by default
#                                     ${XDG_CACHE_HOME:-~/.cache}/trot/python-venv)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv=${TROT_PYTHON_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/trot/python-venv}
# setuptools is the SDK's build backend, pinned as worker/python/pyproject.toml pins it.
"$here/pinned-venv.sh" "$venv" grpcio==1.85.1 grpcio-tools==1.85.1 protobuf==7.37.0 \
    setuptools==84.2.1 pybullet==3.2.7 numpy==2.4.6
# Built with the venv's pinned setuptools and grpcio-tools (no isolated build environment to
# download), its dependencies being those pinned above.
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation --no-deps \
    --force-reinstall "$here/../../worker/python"
echo "trot-evaluator installed in $venv from worker/python"
