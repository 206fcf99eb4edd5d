#!/usr/bin/env bash
# Makes the Python venv tests/kubernetes.rs validates the manifests with: kubernetes-validate
# (the Kubernetes schemas, 1.25 to 1.37) and jsonschema (for the ScaledObject's own schema),
# from PyPI, at pinned versions. .ci/run calls it before the tests; run it by hand to run
# tests/kubernetes.rs here. Done once: a venv that already has both is left as it is.
#
#   deploy/kubernetes/ci-setup.sh        (the venv: $TROT_KUBERNETES_VENV, by default
#                                         ${XDG_CACHE_HOME:-~/.cache}/trot/kubernetes-venv)
set -euo pipefail
venv=${TROT_KUBERNETES_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/trot/kubernetes-venv}
"$(dirname "$0")/../python/pinned-venv.sh" "$venv" kubernetes-validate==1.37.0 jsonschema==4.26.0
