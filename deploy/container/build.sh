#!/bin/sh
# Builds the trot container image from a host release build: FROM scratch with the stripped
# binary and the shared libraries ldd lists (glibc resolves the Compose service names itself:
# its DNS and files lookups are built in since 2.34). No image is pulled.
#
#   deploy/container/build.sh [TAG]        (default trot:latest; CARGO_TARGET_DIR is honoured)
#
# TROT_BINARY=PATH packs that binary instead of building one (the tests pass the binary cargo
# built for them).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
tag=${1:-trot:latest}
if [ -n "${TROT_BINARY:-}" ]; then
    binary=$TROT_BINARY
else
    cargo build --release --manifest-path "$repo/Cargo.toml" --bin trot
    binary="${CARGO_TARGET_DIR:-$repo/target}/release/trot"
fi

context=$(mktemp -d)
trap 'rm -rf "$context"' EXIT
mkdir -p "$context/rootfs/etc" "$context/data/cache"
objcopy --strip-debug "$binary" "$context/rootfs/trot"
for lib in $(ldd "$binary" | awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }'); do
    mkdir -p "$context/rootfs$(dirname "$lib")"
    cp -L "$lib" "$context/rootfs$lib"
done
# Host names from /etc/hosts first, then DNS (Docker's resolver answers service names).
echo 'hosts: files dns' > "$context/rootfs/etc/nsswitch.conf"
cp "$here/Dockerfile" "$context/Dockerfile"
docker build --quiet --tag "$tag" "$context" >/dev/null
docker image inspect --format "built $tag: {{.Size}} bytes" "$tag"
