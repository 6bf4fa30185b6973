#!/bin/sh
# deploy/k8s against the Kubernetes schemas (tests/k8s/validate.js, with the kubernetes-models
# package that scripts/setup installs into tests/k8s/node_modules), and its ConfigMap's config
# through ddq itself. Usage: k8s_test.sh SOURCE_DIR DDQ_BINARY
set -eu
src=$1 ddq=$2
# Exit 77 (skipped), naming what is missing, without node or the npm package.
command -v node >/dev/null || { echo "SKIP: node is not installed (scripts/setup installs nodejs)"; exit 77; }
[ -d "$src/tests/k8s/node_modules/kubernetes-models" ] ||
  { echo "SKIP: tests/k8s/node_modules/kubernetes-models is missing (scripts/setup installs it from npm)"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
node "$src/tests/k8s/validate.js" "$src/deploy/k8s" "$tmp/train.yaml"
"$ddq" config --config "$tmp/train.yaml" > "$tmp/resolved.yaml"
grep -q 'profile: "cluster"' "$tmp/resolved.yaml"
grep -q 'allow_insecure: false' "$tmp/resolved.yaml"
# The config as the learner's pod runs it: on the cluster profile, with no discovery server
# behind it and without a PKI it is refused; with the Secret's files it would start.
if "$ddq" learner --out "$tmp/run" --config "$tmp/train.yaml" > /dev/null 2> "$tmp/refused.err"; then
  echo "the learner started on the k8s config without DDS Security"; exit 1
fi
grep -q "DDS Security is off" "$tmp/refused.err"
echo "deploy/k8s: the ConfigMap's config loads in ddq"
