// Validates every manifest in deploy/k8s against the Kubernetes API schemas of the
// kubernetes-models package (issue 20 §3), then checks what ddq needs of them. Exits non-zero
// naming the file, the object and the first problem.
// Usage: node tests/k8s/validate.js DEPLOY_K8S_DIR
"use strict";
const fs = require("fs");
const path = require("path");
const yaml = require("js-yaml");

const dir = process.argv[2];
if (!dir) {
  console.error("usage: validate.js DEPLOY_K8S_DIR");
  process.exit(2);
}

// "apps/v1" + "StatefulSet" -> the package's model class.
function modelOf(apiVersion, kind) {
  const group = apiVersion.includes("/") ? apiVersion : apiVersion;
  const file = path.join("kubernetes-models", group, kind);
  try {
    return require(file)[kind];
  } catch (e) {
    throw new Error(`no schema for ${apiVersion} ${kind}`);
  }
}

function validate(doc) {
  if (!doc || typeof doc !== "object") throw new Error("not an object");
  if (!doc.apiVersion || !doc.kind) throw new Error("no apiVersion or kind");
  const Model = modelOf(doc.apiVersion, doc.kind);
  new Model(doc).validate();  // throws with the schema's complaint
}

// The validator itself must refuse a bad object; otherwise the test proves nothing.
for (const bad of [
  {apiVersion: "apps/v1", kind: "StatefulSet", metadata: {name: "x"},
   spec: {replicas: "one", selector: {}, serviceName: "x", template: {}}},
  {apiVersion: "batch/v1", kind: "Job", metadata: {name: "x"},
   spec: {completionMode: "Sometimes", template: {spec: {containers: []}}}},
]) {
  let refused = false;
  try { validate(bad); } catch (e) { refused = true; }
  if (!refused) {
    console.error(`the schema check accepted a bad ${bad.kind}: the validator is broken`);
    process.exit(1);
  }
}

const objects = [];
for (const file of fs.readdirSync(dir).filter((f) => f.endsWith(".yaml")).sort()) {
  const docs = yaml.loadAll(fs.readFileSync(path.join(dir, file), "utf8")).filter((d) => d);
  for (const doc of docs) {
    const name = `${file}: ${doc.kind || "?"} ${(doc.metadata || {}).name || "?"}`;
    try {
      validate(doc);
    } catch (e) {
      console.error(`${name}: ${e.message}`);
      process.exit(1);
    }
    objects.push({file, name, doc});
    console.log(`valid: ${name}`);
  }
}

function need(cond, what) {
  if (!cond) {
    console.error(`deploy/k8s: ${what}`);
    process.exit(1);
  }
}
const find = (kind, name) => objects.find((o) => o.doc.kind === kind && o.doc.metadata.name === name);
const learner = find("StatefulSet", "ddq-learner");
need(learner, "no StatefulSet ddq-learner");
const ls = learner.doc.spec;
need((ls.volumeClaimTemplates || []).length === 1, "the learner has no volume for its checkpoints");
need(ls.template.spec.containers[0].volumeMounts.some((m) => m.mountPath === "/var/lib/ddq"),
     "the learner's volume is not mounted at /var/lib/ddq");
need(ls.template.spec.containers[0].args.includes("--resume"), "the learner does not --resume");
const actors = find("Job", "ddq-actors");
need(actors, "no Job ddq-actors");
const as = actors.doc.spec;
need(as.completionMode === "Indexed", "the actors' Job is not Indexed");
need(as.completions === as.parallelism, "the actors' completions and parallelism differ");
const args = as.template.spec.containers[0].args;
need(args[args.indexOf("--id") + 1] === "$(JOB_COMPLETION_INDEX)",
     "the actor id is not JOB_COMPLETION_INDEX");
need(Number(args[args.indexOf("--actors") + 1]) === as.completions,
     "--actors is not the Job's completions");
// Secured (docs/SECURITY.md): each role's pod mounts its own Secret, never another role's key,
// joins with that role, and discovers by unicast (Fast DDS 2.9 has no secure discovery server).
for (const [who, spec, role] of [["learner", ls, "learner"], ["actors", as, "actor"]]) {
  const c = spec.template.spec.containers[0];
  const mount = c.volumeMounts.find((m) => m.mountPath === "/etc/ddq/pki");
  need(mount && mount.readOnly, `the ${who} do not mount the PKI read-only at /etc/ddq/pki`);
  const vol = spec.template.spec.volumes.find((v) => v.name === mount.name);
  need(vol.secret && vol.secret.secretName === `ddq-pki-${role}`,
       `the PKI of the ${who} is not the Secret ddq-pki-${role}`);
  need(vol.secret.defaultMode === 0o400, `the PKI files of the ${who} are not mode 0400`);
  need(c.args.includes("dds.security_dir=/etc/ddq/pki") &&
       c.args.includes(`dds.security_role=${role}`), `the ${who} do not join as ${role}`);
  need(c.args.some((a) => a.startsWith("dds.initial_peers=")),
       `the ${who} have no dds.initial_peers`);
  need(!c.args.includes("dds.allow_insecure=true"), `the ${who} run without DDS Security`);
}
need(args.includes("dds.initial_peers=ddq-learner-0.ddq-learner"),
     "the actors do not announce themselves to the learner's pod");
const config = find("ConfigMap", "ddq-config");
need(config, "no ConfigMap ddq-config");
const cfg = yaml.load(config.doc.data["train.yaml"]);
need(cfg.dds.discovery_server === undefined && cfg.dds.allow_insecure !== true,
     "the config names a discovery server or allows running without DDS Security");
need(cfg.service.actors === as.completions, "service.actors is not the Job's completions");
// The config must load in ddq itself: written out for the caller (the ctest) to check.
if (process.argv[3]) fs.writeFileSync(process.argv[3], config.doc.data["train.yaml"]);
console.log(`deploy/k8s: ${objects.length} objects valid`);
