#include "core/run_config.h"

#include <sstream>

namespace ddq {

void VisitRunDef(RunDef& d, FieldVisitor& v) {
  v.Field("seed", d.seed, "base seed; arena i's episode e uses MixSeed(seed, i, e)");
  v.Field("arenas", d.arenas, 1, 4096, "arenas stepped side by side in one process");
  v.Field("threads", d.threads, 1, 256, "worker threads for the arenas (results do not depend on it)");
}

ConfigSchema MakeSchema(DdqConfig& cfg) {
  ConfigSchema schema;
  schema.Add({"run", [&cfg](FieldVisitor& v) { VisitRunDef(cfg.run, v); }, nullptr});
  schema.Add({"arena", [&cfg](FieldVisitor& v) { VisitArenaDef(cfg.arena, v); },
              [&cfg] { ValidateArenaDef(cfg.arena); }});
  schema.Add({"oracle", [&cfg](FieldVisitor& v) { VisitOracleDef(cfg.oracle, v); }, nullptr});
  schema.Add({"learner", [&cfg](FieldVisitor& v) { VisitLearnerDef(cfg.learner, v); },
              [&cfg] { ValidateLearnerDef(cfg.learner); }});
  schema.Add({"train", [&cfg](FieldVisitor& v) { VisitTrainDef(cfg.train, v); }, nullptr});
  schema.Add({"dds", [&cfg](FieldVisitor& v) { VisitDdsDef(cfg.dds, v); },
              [&cfg] { ValidateDdsDef(cfg.dds); }});
  schema.Add({"service", [&cfg](FieldVisitor& v) { VisitServiceDef(cfg.service, v); }, nullptr});
  return schema;
}

DdqConfig LoadConfig(const std::string& file, const std::vector<std::string>& sets) {
  DdqConfig cfg;
  ConfigSchema schema = MakeSchema(cfg);
  if (!file.empty()) schema.ApplyYamlFile(file);
  for (const auto& s : sets) schema.ApplySet(s);
  schema.Validate();
  return cfg;
}

namespace {
// `base`, then the YAML text, then each "section.key=value", then validation.
DdqConfig ApplyConfigText(DdqConfig cfg, const std::string& yaml, const std::string& origin,
                          const std::vector<std::string>& sets) {
  ConfigSchema schema = MakeSchema(cfg);
  schema.ApplyYamlText(yaml, origin);
  for (const auto& s : sets) schema.ApplySet(s);
  schema.Validate();
  return cfg;
}
}  // namespace

DdqConfig LoadConfigText(const std::string& yaml, const std::string& origin,
                         const std::vector<std::string>& sets) {
  return ApplyConfigText(DdqConfig{}, yaml, origin, sets);
}

const std::vector<LaterKey>& LaterConfigKeys() {
  static const std::vector<LaterKey> keys = {
      {"arena.hold_bonus", "0"},       // no bonus before it
      {"arena.penalty_scale", "1"},    // the paper's unscaled penalties
      {"learner.learning_rate_end", nullptr},  // unused without a decay
      {"learner.learning_rate_decay_episodes", "0"},  // a constant step size
      {"arena.proximity_penalty", "0"},
      {"arena.proximity_margin", nullptr},  // unused without the penalty
      {"learner.q_layers", "1"},  // the only Q-network shape before it
      {"arena.box_proximity_penalty", "0"},
      {"arena.box_proximity_margin", nullptr},
  };
  return keys;
}

DdqConfig LoadStoredConfig(const std::string& yaml, const std::string& origin) {
  DdqConfig before_new_keys;
  ConfigSchema schema = MakeSchema(before_new_keys);
  for (const LaterKey& k : LaterConfigKeys())
    if (k.when_absent) schema.ApplySet(std::string(k.key) + "=" + k.when_absent);
  return ApplyConfigText(before_new_keys, yaml, origin, {});
}

std::vector<std::string> RunDifferences(const DdqConfig& a, const DdqConfig& b) {
  DdqConfig x = a;
  x.train = b.train;
  x.run.threads = b.run.threads;
  x.dds = b.dds;
  x.service = b.service;
  // Both texts come from the same schema, so line k of one is the same key as line k of the
  // other: "section:" lines, then "  key: value" lines.
  std::istringstream ya(ConfigToYaml(x)), yb(ConfigToYaml(b));
  std::vector<std::string> out;
  std::string la, lb, section;
  while (std::getline(ya, la) && std::getline(yb, lb)) {
    if (!la.empty() && la[0] != ' ') {
      section = la.substr(0, la.find(':'));
      continue;
    }
    if (la == lb) continue;
    const size_t indent = la.find_first_not_of(' '), colon = la.find(':');
    auto value = [](const std::string& line) {
      const size_t c = line.find(':');
      return c == std::string::npos ? line : line.substr(c + 2);
    };
    out.push_back(section + "." + la.substr(indent, colon - indent) + ": " + value(la) + " -> " +
                  value(lb));
  }
  return out;
}

bool SameRun(const DdqConfig& a, const DdqConfig& b) { return RunDifferences(a, b).empty(); }

std::string ConfigToYaml(const DdqConfig& cfg, bool with_docs) {
  DdqConfig copy = cfg;
  return MakeSchema(copy).ToYaml(with_docs);
}

}  // namespace ddq
