#!/usr/bin/env bash
# What tests/kubernetes.rs needs: kubectl, which renders the manifests with its built-in
# kustomize (`kubectl kustomize`; Debian's kubernetes-client package, installed if kubectl is
# missing, as root), and the Python venv it validates them with: kubernetes-validate (the
# Kubernetes schemas, 1.25 to 1.37) and jsonschema (for the ScaledObject's own schema), from
# PyPI, at pinned versions. .ci/run calls it before the tests; run it by hand to run
# tests/kubernetes.rs here. Done once: what is already there is left as it is.
#
#   deploy/kubernetes/ci-setup.sh        (the venv: $TROT_KUBERNETES_VENV, by default
#                                         ${XDG_CACHE_HOME:-~/.cache}/trot/kubernetes-venv)
set -euo pipefail

say() { echo "kubernetes ci-setup: $*" >&2; }

if ! command -v kubectl >/dev/null 2>&1; then
    say "installing Debian's kubernetes-client (kubectl)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends kubernetes-client >/dev/null
fi
say "$(kubectl version --client 2>&1 | head -n1)"
venv=${TROT_KUBERNETES_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/trot/kubernetes-venv}
"$(dirname "$0")/../python/pinned-venv.sh" "$venv" kubernetes-validate==1.37.0 jsonschema==4.26.0
