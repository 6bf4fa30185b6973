#!/usr/bin/env bash
# Every stock Debian 12 machine's /etc/hosts lists `::1 localhost` beside `127.0.0.1
# localhost`, and the resolver answers ::1 first (CI's machine has only the IPv4 line). This
# runs the tests that resolve `localhost` with the system resolver again under that file (a
# private mount namespace, so the host's own /etc/hosts is never touched), and then the real
# commands: `ddq serve --listen localhost:0` must be reachable at the URL it writes, and a
# `ddq push` to `http://localhost:PORT` must land.
# Usage: stock_hosts_test.sh BUILD_DIR DDQ_BINARY SNAPSHOT. Exit 77 (skipped) where a mount
# namespace cannot be made.
set -euo pipefail
build=$1
ddq=$2
snapshot=$3
skip() { echo "SKIP: $*" >&2; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "needs root (a private mount namespace for /etc/hosts)"
command -v unshare >/dev/null || skip "unshare (util-linux) is not installed"
unshare --mount true 2>/dev/null || skip "unshare --mount is not permitted here"
work=$(mktemp -d "${TMPDIR:-/tmp}/ddq-stock-hosts.XXXXXX")
trap 'rm -rf "$work"' EXIT
# Debian 12's /etc/hosts as netbase and the installer write it (the host name lines aside).
printf '127.0.0.1\tlocalhost\n::1\t\tlocalhost ip6-localhost ip6-loopback\nff02::1\t\tip6-allnodes\nff02::2\t\tip6-allrouters\n' > "$work/hosts"

export build ddq snapshot work
unshare --mount bash -euo pipefail -c '
  mount --bind "$work/hosts" /etc/hosts
  first=$(getent ahosts localhost | awk "NR==1{print \$1}")
  echo "under the stock /etc/hosts, localhost resolves first to $first"
  "$build/tests/config_tests" --gtest_filter=ServiceConfig.LocalhostResolvesToLoopbackOnThisMachine
  "$build/tests/metrics_tests" --gtest_filter=MetricsServer.LocalhostIsServedWhereItsTargetSays
  "$build/tests/model_server_unit_tests" --gtest_filter=ServerPort.LocalhostIsServedWhereItsUrlSays
  "$ddq" serve --store "$work/store" --listen localhost:0 --address-file "$work/addr.json" \
    > "$work/serve.out" 2> "$work/serve.err" &
  server=$!
  trap "kill $server 2>/dev/null; wait $server 2>/dev/null || true" EXIT
  for _ in $(seq 1 300); do [ -f "$work/addr.json" ] && break; sleep 0.1; done
  [ -f "$work/addr.json" ] || { echo "FAIL: ddq serve wrote no address: $(cat "$work/serve.err")"; exit 1; }
  url=$(sed -n "s/.*\"url\":\"\\([^\"]*\\)\".*/\\1/p" "$work/addr.json")
  echo "ddq serve --listen localhost:0 says $url"
  grep -q "model server: .localhost. is" "$work/serve.err" ||
    { echo "FAIL: the server did not log what localhost resolved to: $(cat "$work/serve.err")"; exit 1; }
  port=${url##*:}
  "$ddq" push --server "$url" --snapshot "$snapshot"
  "$ddq" push --server "http://localhost:$port" --snapshot "$snapshot"
'
echo "PASS"
