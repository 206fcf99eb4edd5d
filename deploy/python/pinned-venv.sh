#!/usr/bin/env bash
# A Python venv holding these pinned requirements (from PyPI), for the tests that run Python:
# the CI setups of deploy/kubernetes and deploy/python call it. A venv that already has every
# one at its version is left as it is; otherwise it is made (if missing) and they are installed.
#
#   deploy/python/pinned-venv.sh VENV NAME==VERSION...
set -euo pipefail
venv=$1
shift
if [ -x "$venv/bin/python" ] && "$venv/bin/python" - "$@" <<'PY'
import sys
from importlib.metadata import PackageNotFoundError, version
try:
    sys.exit(any(version(r.split("==")[0]) != r.split("==")[1] for r in sys.argv[1:]))
except PackageNotFoundError:
    sys.exit(1)
PY
then
    echo "$* ready in $venv"
    exit 0
fi
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "$@"
echo "$* installed in $venv"
