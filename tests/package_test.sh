#!/usr/bin/env bash
# The installed package: `cmake --install` of this build tree into a fresh prefix,
# then a separate project (tests/package) that finds it with find_package(ddq), links
# ddq::policy, ddq::observation and ddq::io, loads a real snapshot and acts, as the build tree's
# own policy_probe does, with the same actions. The installed ddq prints its version.
# Usage: package_test.sh SOURCE_DIR BUILD_DIR PROBE_BINARY SNAPSHOT
set -euo pipefail
src=$1 build=$2 probe=$3 snapshot=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log"
for f in bin/ddq lib/cmake/ddq/ddqConfig.cmake include/ddq/core/policy/policy.h \
         include/ddq/snapshot.pb.h lib/libddq_policy.a; do
  [ -e "$tmp/prefix/$f" ] || { echo "FAIL: the install has no $f"; exit 1; }
done
"$tmp/prefix/bin/ddq" --version | grep -Eq '^ddq [0-9]+\.[0-9]+\.[0-9]+ \(git ' ||
  { echo "FAIL: the installed ddq --version"; exit 1; }
# The consumer is built with the same compiler and flags as this tree (a sanitizer build's
# libraries need its runtime, which their exported link options bring).
cxx=$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$build/CMakeCache.txt")
if ! cmake -S "$src/tests/package" -B "$tmp/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_PREFIX_PATH="$tmp/prefix" \
      -DPROBE_SOURCE="$src/tests/deps/policy_probe.cc" > "$tmp/configure.log" 2>&1; then
  cat "$tmp/configure.log"; echo "FAIL: find_package(ddq) did not configure"; exit 1
fi
if ! cmake --build "$tmp/consumer" > "$tmp/build.log" 2>&1; then
  cat "$tmp/build.log"; echo "FAIL: the consumer did not build against the package"; exit 1
fi
# It compiled against the installed headers, not this source tree's.
grep -q -- "-isystem $tmp/prefix/include/ddq\|-I$tmp/prefix/include/ddq" \
  "$tmp/consumer/build.ninja" || { echo "FAIL: not built against the install"; exit 1; }
want=$("$probe" "$snapshot")
got=$("$tmp/consumer/consumer" "$snapshot")
echo "build tree: $want"
echo "installed:  $got"
[[ $got =~ ^actions\ [0-9]+\ [0-9]+\ [0-9]+\ of\ [0-9]+$ ]] || { echo "FAIL: consumer output"; exit 1; }
[ "$got" = "$want" ] || { echo "FAIL: the installed libraries act differently"; exit 1; }
# The defaults of a portable, test-free build: BUILD_TESTING=OFF configures no test and needs
# no GoogleTest; DDQ_NATIVE is off unless asked for.
if ! cmake -S "$src" -B "$tmp/notests" -G Ninja -DBUILD_TESTING=OFF > "$tmp/notests.log" 2>&1; then
  cat "$tmp/notests.log"; echo "FAIL: BUILD_TESTING=OFF does not configure"; exit 1
fi
if grep -qiE "gtest|gmock" "$tmp/notests/build.ninja"; then
  echo "FAIL: BUILD_TESTING=OFF still builds GoogleTest targets"; exit 1
fi
grep -q "build bin/ddq:" "$tmp/notests/build.ninja" || { echo "FAIL: no ddq target"; exit 1; }
if grep -q -- "-march=native" "$tmp/notests/build.ninja"; then
  echo "FAIL: -march=native without DDQ_NATIVE=ON"; exit 1
fi
if [ -e "$tmp/notests/CTestTestfile.cmake" ] &&
   grep -rq "add_test" "$tmp/notests" --include=CTestTestfile.cmake; then
  echo "FAIL: BUILD_TESTING=OFF registered tests"; exit 1
fi
echo "PASS: find_package(ddq) from the install loads a snapshot and acts; BUILD_TESTING=OFF builds no tests"
