// The root config of every ddq command: one section per definition struct.
//   run:    seeds and parallelism
//   arena:  ArenaDef (core/arena_def.h)
//   oracle: OracleDef (core/oracle.h)
//   learner: LearnerDef, train: TrainDef (core/learner_def.h)
//   dds, service: DdsDef, ServiceDef (core/service_def.h): the distributed service
//   twin:   TwinDef (core/twin_def.h): the digital twin's robots (not part of a training run)
//   bridge: BridgeDef (core/bridge_def.h): the bridge to the robots (not part of a training run)
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/config/arena_def.h"
#include "core/config/bridge_def.h"
#include "core/config/config.h"
#include "core/config/learner_def.h"
#include "core/config/oracle_def.h"
#include "core/config/service_def.h"
#include "core/config/twin_def.h"

namespace ddq {

struct RunDef {
  uint64_t seed = 1;
  int arenas = 8;
  int threads = 1;
};

// The fields' units, ranges and meanings, written once: YAML keys, --set, range checks, the
// resolved-config dump and `ddq config --doc` all come from here.
inline void VisitRunDef(RunDef& d, FieldVisitor& v) {
  v.Field("seed", d.seed, "base seed; arena i's episode e uses MixSeed(seed, i, e)");
  v.Field("arenas", d.arenas, 1, 4096, "arenas stepped side by side in one process");
  v.Field("threads", d.threads, 1, 256,
          "worker threads for the arenas (results do not depend on it)");
}

struct DdqConfig {
  RunDef run;
  ArenaDef arena;
  OracleDef oracle;
  LearnerDef learner;
  TrainDef train;
  DdsDef dds;
  ServiceDef service;
  TwinDef twin;
  BridgeDef bridge;
};

// True when `a` and `b` define the same training run: everything but the budget/cadence
// (`train`), the deployment (`run.threads`, `dds`, `service`), the twin and the bridge is equal. A
// checkpoint only resumes under a config that is the same run.
bool SameRun(const DdqConfig& a, const DdqConfig& b);
// The fields that make `a` and `b` different runs, each as "section.key: a's -> b's"
// (empty exactly when SameRun).
std::vector<std::string> RunDifferences(const DdqConfig& a, const DdqConfig& b);

// A schema whose sections refer to `cfg`; keep `cfg` alive while using it.
ConfigSchema MakeSchema(DdqConfig& cfg);

// Defaults, then the YAML file (if any), then each "section.key=value" in order, then
// validation. Throws ConfigError naming the key.
DdqConfig LoadConfig(const std::string& file, const std::vector<std::string>& sets);
// The same from YAML text (e.g. the config stored in a snapshot).
DdqConfig LoadConfigText(const std::string& yaml, const std::string& origin,
                         const std::vector<std::string>& sets = {});

// A key added to the schema after the first configs were stored with results (2026-12-12).
struct LaterKey {
  const char* key;          // "section.field"
  const char* when_absent;  // the value that reproduces what a config written before the key
                            // did; nullptr when today's default already does
};
// Every such key outside the deployment sections (dds, service), the twin and the bridge (not
// part of a training run), in the order they came. A
// new key that changes what a run does goes here as well;
// Config.EveryLaterKeySaysWhatItsAbsenceMeant fails until it does.
const std::vector<LaterKey>& LaterConfigKeys();

// A config this program stored with its results (a snapshot's or a checkpoint's). Such files
// are fully resolved, so a key missing from one was added after it was written; it takes its
// LaterConfigKeys() value, which reproduces how that file's run behaved, not today's default.
DdqConfig LoadStoredConfig(const std::string& yaml, const std::string& origin);

// The ("section.key", value) pairs of a config in ConfigToYaml's layout, in file order; doc
// comments are left out.
std::vector<std::pair<std::string, std::string>> ConfigEntries(const std::string& yaml);

// The fully resolved config as YAML (what every run writes next to its results).
std::string ConfigToYaml(const DdqConfig& cfg, bool with_docs = false);

}  // namespace ddq
