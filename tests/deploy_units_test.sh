#!/bin/sh
# systemd-analyze verify on the units in deploy/systemd, with ExecStart pointed at this build's
# ddq (verify checks that the binary exists) and the environment file made optional.
# Exit 77 (skipped) where systemd-analyze is not installed.
set -eu
src=$1 ddq=$2
command -v systemd-analyze > /dev/null || { echo "systemd-analyze is not installed: skipped"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for unit in "$src"/deploy/systemd/*.service; do
  sed -e "s|/usr/local/bin/ddq|$ddq|" -e 's|^EnvironmentFile=/|EnvironmentFile=-/|' "$unit" \
    > "$tmp/$(basename "$unit")"
done
systemd-analyze verify "$tmp"/*.service
echo "verified: $(ls "$tmp")"
