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
# A template is verified as an instance too (its %i expanded).
instances=""
for t in "$tmp"/*@.service; do
  [ -e "$t" ] && instances="$instances ${t%@.service}@0.service"
done
# verify exits 0 on an unknown key or a bad value (it only warns, and ignores the line), so
# any message at all fails the test.
# shellcheck disable=SC2086
if ! systemd-analyze verify "$tmp"/*.service $instances > "$tmp/verify.log" 2>&1 ||
   [ -s "$tmp/verify.log" ]; then
  cat "$tmp/verify.log"
  exit 1
fi
for want in ddq-bridge ddq-discovery ddq-learner ddq-model-server ddq-actor@; do
  [ -e "$tmp/$want.service" ] || { echo "deploy/systemd/$want.service is missing"; exit 1; }
done
# Secured as they come: the learner and the actors join with their role's identity, loaded as
# credentials from /etc/ddq/pki, and neither allows running without DDS Security.
for pair in ddq-learner:learner ddq-actor@:actor; do
  unit="$src/deploy/systemd/${pair%%:*}.service" role=${pair##*:}
  for f in ca.cert.pem "$role.cert.pem" "$role.key.pem" governance.p7s permissions.p7s; do
    grep -q "^LoadCredential=$f:/etc/ddq/pki/$f\$" "$unit" || { echo "$unit does not load $f"; exit 1; }
  done
  grep -q "^ExecStart=.* --set dds.security_dir=%d dds.security_role=$role " "$unit" ||
    { echo "$unit does not join as $role with its credentials"; exit 1; }
  ! grep -q "allow_insecure" "$unit" || { echo "$unit allows running without DDS Security"; exit 1; }
done
echo "verified: $(cd "$tmp" && ls ./*.service)"
