#include "core/config/run_config.h"

#include <sstream>

namespace ddq {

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
  schema.Add({"service", [&cfg](FieldVisitor& v) { VisitServiceDef(cfg.service, v); },
              [&cfg] { ValidateServiceDef(cfg.service); }});
  schema.Add({"twin", [&cfg](FieldVisitor& v) { VisitTwinDef(cfg.twin, v); }, nullptr});
  schema.Add({"bridge", [&cfg](FieldVisitor& v) { VisitBridgeDef(cfg.bridge, v); }, nullptr});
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
      {"arena.hold_bonus", "0"},                      // no bonus before it
      {"arena.penalty_scale", "1"},                   // the paper's unscaled penalties
      {"learner.learning_rate_end", nullptr},         // unused without a decay
      {"learner.learning_rate_decay_episodes", "0"},  // a constant step size
      {"arena.proximity_penalty", "0"},
      {"arena.proximity_margin", nullptr},  // unused without the penalty
      {"learner.q_layers", "1"},            // the only Q-network shape before it
      {"arena.box_proximity_penalty", "0"},
      {"arena.box_proximity_margin", nullptr},
      {"train.early_stop_evals", "0"},        // the whole budget
      {"learner.batched_planning", "false"},  // each planning batch imagined on its own
      {"learner.planning_thread", "false"},   // one learner thread
      {"learner.lr_batch_scaling", "none"},   // the step size as set, whatever the batch
      {"learner.lr_reference_batch", nullptr},
      // The world distribution and dynamics randomisation: today's defaults are the
      // paper's gate world with perfect robots, which is what every run before them had.
      {"train.eval_suite", nullptr},
      {"arena.box_size_jitter", nullptr},
      {"arena.family_gate", nullptr},
      {"arena.family_wall", nullptr},
      {"arena.family_blocks", nullptr},
      {"arena.family_none", nullptr},
      {"arena.divider_thickness", nullptr},
      {"arena.door_width_min", nullptr},
      {"arena.door_width_max", nullptr},
      {"arena.divider_end_gap", nullptr},
      {"arena.divider_tilt_deg", nullptr},
      {"arena.door_offset", nullptr},
      {"arena.blocks_min", nullptr},
      {"arena.blocks_max", nullptr},
      {"arena.block_length_min", nullptr},
      {"arena.block_length_max", nullptr},
      {"arena.block_width_min", nullptr},
      {"arena.block_width_max", nullptr},
      {"arena.actuation_gain_spread", nullptr},
      {"arena.actuation_dead_zone", nullptr},
      {"arena.command_latency", nullptr},
      {"arena.position_noise", nullptr},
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

std::vector<std::pair<std::string, std::string>> ConfigEntries(const std::string& yaml) {
  std::vector<std::pair<std::string, std::string>> out;
  std::istringstream in(yaml);
  std::string line, section;
  while (std::getline(in, line)) {
    const size_t colon = line.find(':');
    if (line.empty() || line[0] == '#' || colon == std::string::npos) continue;
    if (line[0] != ' ') {
      section = line.substr(0, colon);
      continue;
    }
    const size_t indent = line.find_first_not_of(' ');
    std::string value = line.substr(colon + 1);
    value = value.substr(0, value.find("  #"));  // the doc comment ToYaml(true) adds
    value.erase(0, value.find_first_not_of(' '));
    value.erase(value.find_last_not_of(' ') + 1);
    out.emplace_back(section + "." + line.substr(indent, colon - indent), value);
  }
  return out;
}

std::vector<std::string> RunDifferences(const DdqConfig& a, const DdqConfig& b) {
  DdqConfig x = a;
  x.train = b.train;
  x.run.threads = b.run.threads;
  x.dds = b.dds;
  x.service = b.service;
  x.twin = b.twin;
  x.bridge = b.bridge;
  // Both texts come from the same schema, so entry k of one is the same key as entry k of the
  // other.
  const auto ea = ConfigEntries(ConfigToYaml(x)), eb = ConfigEntries(ConfigToYaml(b));
  std::vector<std::string> out;
  for (size_t k = 0; k < ea.size() && k < eb.size(); ++k)
    if (ea[k].second != eb[k].second)
      out.push_back(ea[k].first + ": " + ea[k].second + " -> " + eb[k].second);
  return out;
}

bool SameRun(const DdqConfig& a, const DdqConfig& b) { return RunDifferences(a, b).empty(); }

std::string ConfigToYaml(const DdqConfig& cfg, bool with_docs) {
  DdqConfig copy = cfg;
  return MakeSchema(copy).ToYaml(with_docs);
}

}  // namespace ddq
