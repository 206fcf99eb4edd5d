#!/bin/sh
# Measures the Compose recipe on this machine: the time from `docker-compose up` to the first
# evaluation stored, and a split study's wall time on 1 and on 2 workers (one slot each).
# Needs the image (deploy/container/build.sh), the `trot` binary on PATH or in TROT, and root
# (install-secrets.sh gives the secrets to the image's user).
#
#   deploy/compose/bench.sh [STUDY OPTIONS]    (default: --evaluations 80 --seeds 2)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
trot=${TROT:-trot}
study=${*:---evaluations 80 --seeds 2}
work=$(mktemp -d)
project=trot-bench-$$
certs="$work/certs"
export TROT_SECRETS="$work/secrets" TROT_PORT=${TROT_PORT:-50951} TROT_HTTP_PORT=${TROT_HTTP_PORT:-9951}
compose() { docker-compose -p "$project" -f "$here/compose.yaml" "$@" >/dev/null 2>&1; }
trap 'compose down --volumes --timeout 1; rm -rf "$work"' EXIT
"$trot" certs --out "$certs" --server-name localhost --server-name 127.0.0.1 \
    --server-name coordinator >/dev/null
"$here/install-secrets.sh" "$certs" "$TROT_SECRETS" >/dev/null
client="--coordinator https://127.0.0.1:$TROT_PORT --tls-ca $certs/ca.pem --token-file $certs/client-token"
now() { date +%s.%N; }
seconds() { awk "BEGIN { printf \"%.1f\", $1 - $2 }"; }

start=$(now)
compose up -d --scale worker=1
until "$trot" health --coordinator "https://127.0.0.1:$TROT_PORT" --tls-ca "$certs/ca.pem" \
    --timeout 1 >/dev/null 2>&1; do sleep 0.05; done
healthy=$(now)
# shellcheck disable=SC2086
run=$("$trot" run create $client --evaluations 2 --candidates 1 --duration 1)
# shellcheck disable=SC2086
until "$trot" run get "$run" $client --json | grep -Eq '"evaluations_done": ?[1-9]'; do sleep 0.05; done
first=$(now)
echo "up to healthy: $(seconds "$healthy" "$start") s; up to the first evaluation: $(seconds "$first" "$start") s"

for workers in 1 2; do
    compose up -d --scale worker=$workers
    began=$(now)
    # shellcheck disable=SC2086
    "$trot" study split $client $study --out "$work/report-$workers" >/dev/null 2>&1
    echo "split study ($study) on $workers worker(s): $(seconds "$(now)" "$began") s"
done
