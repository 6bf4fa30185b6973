#!/usr/bin/env bash
# A test killed with -9 midway leaves nothing behind once tests/sweep.sh has run:
# fault_tests' Leftovers.DISABLED_MakeOneOfEachAndWaitToBeKilled makes a temp folder, network
# namespaces with an /etc/netns file (as root) and Fast DDS shared-memory segments, and is
# killed; the sweep must remove every one, and nothing of a live process.
# Usage: leftovers_test.sh FAULT_TESTS_BINARY SWEEP_SCRIPT. Exit 77 (skipped) without fastdds.
set -euo pipefail
bin=$1
sweep=$2
skip() { echo "SKIP: $*" >&2; exit 77; }
command -v fastdds >/dev/null || skip "fastdds (fastdds-tools) is not installed: no 'fastdds shm clean'"
work=$(mktemp -d "${TMPDIR:-/tmp}/ddq-leftovers.XXXXXX")
child=""
cleanup() {
  [ -n "$child" ] && kill -9 "$child" 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

shm_before=$(ls /dev/shm | grep '^fastrtps_' | sort || true)
DDQ_LEFTOVERS_MARKER=$work/marker "$bin" --gtest_also_run_disabled_tests \
  --gtest_filter='Leftovers.DISABLED_MakeOneOfEachAndWaitToBeKilled' > "$work/out" 2>&1 &
child=$!
for _ in $(seq 1 600); do [ -f "$work/marker" ] && break; sleep 0.1; done
[ -f "$work/marker" ] || fail "the helper test made nothing within 60 s: $(tail -n 20 "$work/out")"
sleep 0.5  # the participant's segments are made as it starts; the marker comes after
kill -9 "$child"
wait "$child" 2>/dev/null || true
child=""
shm_new=$(comm -13 <(echo "$shm_before") <(ls /dev/shm | grep '^fastrtps_' | sort || true))
cat "$work/marker"
[ -n "$shm_new" ] || fail "the helper left no shared-memory segment to sweep"
while read -r kind name; do
  case $kind in
    dir|etc) [ -e "$name" ] || fail "the killed test did not leave $name (nothing to sweep)" ;;
    netns) [ -e "/var/run/netns/$name" ] || fail "the killed test did not leave namespace $name" ;;
  esac
done < "$work/marker"
grep -q '^netns' "$work/marker" || echo "note: no network namespaces here (not root, or no ip netns exec); the rest is checked"

# A live process's folder must survive the sweep.
live=${TMPDIR:-/tmp}/ddqtest_leftovers_live_$$
mkdir -p "$live"
"$sweep" | tee "$work/sweep.out"
[ -d "$live" ] || fail "the sweep removed $live, whose owner (pid $$) is running"
rmdir "$live"
while read -r kind name; do
  case $kind in
    dir|etc) [ ! -e "$name" ] || fail "$name is still there after the sweep" ;;
    netns) [ ! -e "/var/run/netns/$name" ] || fail "namespace $name is still there after the sweep" ;;
  esac
done < "$work/marker"
for f in $shm_new; do
  [ ! -e "/dev/shm/$f" ] || fail "/dev/shm/$f (the killed participant's) is still there after the sweep"
done
echo "PASS: the sweep removed $(wc -l < "$work/marker") listed leftovers and $(wc -w <<<"$shm_new") shared-memory files"
