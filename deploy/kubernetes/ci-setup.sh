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
requirements=(kubernetes-validate==1.37.0 jsonschema==4.26.0)
if [ -x "$venv/bin/kubernetes-validate" ] && "$venv/bin/python" - "${requirements[@]}" <<'PY'
import sys
from importlib.metadata import PackageNotFoundError, version
try:
    sys.exit(any(version(r.split("==")[0]) != r.split("==")[1] for r in sys.argv[1:]))
except PackageNotFoundError:
    sys.exit(1)
PY
then
    echo "kubernetes-validate ready in $venv"
    exit 0
fi
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "${requirements[@]}"
echo "kubernetes-validate installed in $venv"
