#!/usr/bin/env bash
# Removes what test processes that were killed outright left behind (a killed process runs no
# destructor and no trap). ctest runs it before the first test and after the last (the
# fixture "ddq_leftovers"); it is safe to run by hand at any time. Only leftovers whose owner is
# gone are touched, so tests running alongside keep theirs:
#   - network namespaces named ddq*<pid> (tests/netns_util.h, tests/slurm_test.sh) and their
#     /etc/netns/<namespace> folders, when <pid> is not running;
#   - <tmp>/ddqtest_*_<pid> folders (tests/temp_tree.h), when <pid> is not running;
#   - Fast DDS shared-memory segments in /dev/shm that no live process holds (`fastdds shm
#     clean`, Fast DDS's own tool, which checks each segment's lock).
# Prints what it removed; exits 0.
set -uo pipefail
tmp=${TMPDIR:-/tmp}
dead() { [ -n "$1" ] && ! kill -0 "$1" 2>/dev/null && [ ! -d "/proc/$1" ]; }
removed=0

if [ "$(id -u)" -eq 0 ] && command -v ip >/dev/null 2>&1; then
  for ns in $(ip netns list 2>/dev/null | awk '{print $1}' | grep '^ddq' || true); do
    pid=$(grep -o '[0-9]*$' <<<"$ns")
    if dead "$pid"; then
      ip netns del "$ns" 2>/dev/null && echo "sweep: deleted network namespace $ns" && removed=$((removed + 1))
      rm -rf "/etc/netns/$ns"
    fi
  done
  for d in /etc/netns/ddq*; do
    [ -d "$d" ] || continue
    ns=$(basename "$d")
    pid=$(grep -o '[0-9]*$' <<<"$ns")
    if dead "$pid" && [ ! -e "/var/run/netns/$ns" ]; then
      rm -rf "$d" && echo "sweep: removed $d" && removed=$((removed + 1))
    fi
  done
fi

for d in "$tmp"/ddqtest_*_[0-9]*; do
  [ -d "$d" ] || continue
  [ -O "$d" ] || continue  # only this user's
  pid=${d##*_}
  [[ $pid =~ ^[0-9]+$ ]] || continue
  if dead "$pid"; then rm -rf "$d" && echo "sweep: removed $d" && removed=$((removed + 1)); fi
done

if command -v fastdds >/dev/null 2>&1; then
  before=$(ls /dev/shm 2>/dev/null | grep -c '^fastrtps_' || true)
  fastdds shm clean >/dev/null 2>&1 || true
  after=$(ls /dev/shm 2>/dev/null | grep -c '^fastrtps_' || true)
  if [ "$before" -gt "$after" ]; then
    echo "sweep: removed $((before - after)) Fast DDS shared-memory files of dead processes"
    removed=$((removed + before - after))
  fi
fi
echo "sweep: $removed leftovers removed"
exit 0
