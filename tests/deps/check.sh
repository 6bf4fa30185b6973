#!/usr/bin/env bash
# The dependency rules of docs/ARCHITECTURE.md, checked on the tree and on a built binary:
#   1. no file under actors/, bridge/, twin/ or model_server/ includes a learner/ header, and
#      the bridge and the twin include nothing of each other (they share core/kinematics);
#   2. nothing includes the program (cli/), and deploy/ holds manifests, no code;
#   3. the policy probe (observation + policy libraries only) runs on a real snapshot, and its
#      binary needs no Box2D library and holds no learner or Box2D symbol.
# usage: check.sh SOURCE_DIR PROBE_BINARY SNAPSHOT
set -euo pipefail
src=$1 probe=$2 snapshot=$3
fail=0
if hits=$(grep -rnE '#include "learner/' "$src/actors" "$src/bridge" "$src/twin" "$src/model_server" 2>/dev/null); then
  echo "FAIL: a role outside the learner includes learner code:"; echo "$hits"; fail=1
fi
if hits=$(grep -rnE '#include "twin/' "$src/bridge" 2>/dev/null; grep -rnE '#include "bridge/' "$src/twin" 2>/dev/null); then
  echo "FAIL: the bridge and the twin include each other:"; echo "$hits"; fail=1
fi
libs=()
for d in actors bench bridge core fleet learner model_server supervisor twin idl; do
  [ -d "$src/$d" ] && libs+=("$src/$d")
done
if hits=$(grep -rnE '#include "cli/' "${libs[@]}" 2>/dev/null); then
  echo "FAIL: a library includes the ddq program's code (cli/):"; echo "$hits"; fail=1
fi
if hits=$(find "$src/deploy" -name '*.cc' -o -name '*.h' -o -name '*.cpp' | grep .); then
  echo "FAIL: deploy/ is for manifests, but holds code:"; echo "$hits"; fail=1
fi
out=$("$probe" "$snapshot")
echo "probe: $out"
[[ $out =~ ^actions\ [0-9]+\ [0-9]+\ [0-9]+\ of\ [0-9]+$ ]] || { echo "FAIL: probe output"; fail=1; }
if readelf -d "$probe" | grep -i 'NEEDED.*box2d'; then echo "FAIL: the probe needs Box2D"; fail=1; fi
if nm -C "$probe" | grep -E ' (T|W) .*(b2World::|b2Body::|ddq::DynaQAgent::|ddq::QLearner::|ddq::WorldModel::|ddq::ReplayBuffer::)' | head -5 | grep .; then
  echo "FAIL: Box2D or learner code linked into the probe"; fail=1
fi
[ $fail -eq 0 ] && echo "dependency rules hold"
exit $fail
