#!/bin/sh
# Gives the Compose recipe's containers what they need of a `trot certs` folder, and nothing
# more: copies the CA's certificate, the coordinator's certificate and key and both tokens into
# the folder compose.yaml reads its secrets from, owned by the image's user (10001) and
# readable by it alone (Compose's file secrets are bind mounts that keep the host's owner and
# mode). The CA's key and the client certificate and key stay where they are: keep the CA's
# key offline, it signs certificates the cluster trusts. compose.yaml then hands each service
# only its own (the coordinator: certificate, key, CA, tokens; workers: the CA and the worker
# token). Run it as root (sudo): only root gives files to another user.
#
#   sudo deploy/compose/install-secrets.sh CERTS [SECRETS]
#
# CERTS: the folder `trot certs --out` wrote. SECRETS: where the copies go (TROT_SECRETS, or
# secrets/ beside compose.yaml, as compose.yaml defaults to). A file already there is replaced.
set -eu
[ $# -ge 1 ] || { echo "usage: $0 CERTS [SECRETS]" >&2; exit 2; }
certs=$1
secrets=${2:-${TROT_SECRETS:-$(dirname "$0")/secrets}}
# The image's user and group (deploy/container/Dockerfile).
user=10001
mkdir -p "$secrets"
for name in ca.pem server.pem server-key.pem worker-token client-token; do
    install -o "$user" -g "$user" -m 0400 "$certs/$name" "$secrets/$name"
done
echo "installed in $secrets for user $user: ca.pem server.pem server-key.pem worker-token client-token"
