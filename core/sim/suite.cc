#include "core/sim/suite.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/base/rng.h"
#include "core/config/config.h"
#include "core/sim/oracle.h"

namespace ddq {
namespace {

uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001B3ull;
  return h;
}

// Applies a family's `arena` map to `def` through the arena's own field descriptions, so a key
// is checked (name, type, range) exactly as in a config file.
void ApplyArena(ArenaDef* def, const YAML::Node& arena, const std::string& where) {
  ConfigSchema schema;
  schema.Add({"arena", [def](FieldVisitor& v) { VisitArenaDef(*def, v); },
              [def] { ValidateArenaDef(*def); }});
  YAML::Node doc;
  doc["arena"] = arena;
  schema.ApplyYamlText(YAML::Dump(doc), where);
  schema.Validate();
}

}  // namespace

ArenaDef PapersWorld(const ArenaDef& def) {
  const ArenaDef paper;
  ArenaDef d = def;
  d.box_small_length = paper.box_small_length, d.box_small_width = paper.box_small_width;
  d.box_medium_length = paper.box_medium_length, d.box_medium_width = paper.box_medium_width;
  d.box_big_length = paper.box_big_length, d.box_big_width = paper.box_big_width;
  d.obstacle_length = paper.obstacle_length, d.obstacle_width = paper.obstacle_width;
  d.obstacle_gap = paper.obstacle_gap;
  d.start_noise = paper.start_noise, d.layout_clearance = paper.layout_clearance;
  d.min_box_distance = paper.min_box_distance, d.max_box_distance = paper.max_box_distance;
  d.box_size_jitter = paper.box_size_jitter;
  d.family_gate = paper.family_gate, d.family_wall = paper.family_wall;
  d.family_blocks = paper.family_blocks, d.family_none = paper.family_none;
  d.divider_thickness = paper.divider_thickness;
  d.door_width_min = paper.door_width_min, d.door_width_max = paper.door_width_max;
  d.divider_end_gap = paper.divider_end_gap, d.divider_tilt_deg = paper.divider_tilt_deg;
  d.door_offset = paper.door_offset;
  d.blocks_min = paper.blocks_min, d.blocks_max = paper.blocks_max;
  d.block_length_min = paper.block_length_min, d.block_length_max = paper.block_length_max;
  d.block_width_min = paper.block_width_min, d.block_width_max = paper.block_width_max;
  return PerfectRobots(d);
}

ArenaDef PerfectRobots(const ArenaDef& def) {
  const ArenaDef paper;
  ArenaDef d = def;
  d.actuation_gain_spread = paper.actuation_gain_spread;
  d.actuation_dead_zone = paper.actuation_dead_zone;
  d.command_latency = paper.command_latency, d.position_noise = paper.position_noise;
  return d;
}

Suite ParseSuite(const ArenaDef& base, const std::string& yaml, const std::string& origin,
                 const std::string& dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    ThrowConfigError(origin, std::string("not valid YAML: ") + e.what());
  }
  if (!root.IsMap()) ThrowConfigError(origin, "a suite must be a map with episodes and families");
  Suite suite;
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) ThrowConfigError(origin, "a key must be a plain name");
    const std::string key = kv.first.Scalar();
    if (key == "episodes") {
      try {
        suite.episodes = kv.second.as<int>();
      } catch (const YAML::Exception&) {
        ThrowConfigError(origin + ": episodes", "must be a whole number");
      }
      if (suite.episodes < 1 || suite.episodes > 1000000)
        ThrowConfigError(origin + ": episodes", "must be in [1, 1000000]");
    } else if (key != "families") {
      ThrowConfigError(origin + ": " + key, "unknown key (want episodes, families)");
    }
  }
  const YAML::Node families = root["families"];
  if (!families || !families.IsMap() || families.size() == 0)
    ThrowConfigError(origin + ": families", "must be a map from family names to families");
  for (const auto& kv : families) {
    if (!kv.first.IsScalar())
      ThrowConfigError(origin + ": families", "a family's name must be plain text");
    SuiteFamily f;
    f.name = kv.first.Scalar();
    const std::string where = origin + ": families." + f.name;
    const YAML::Node& n = kv.second;
    if (!n.IsNull() && !n.IsMap()) ThrowConfigError(where, "must be a map (arena, layouts) or {}");
    f.arena = PapersWorld(base);
    if (n.IsMap())
      for (const auto& item : n) {
        const std::string k = item.first.IsScalar() ? item.first.Scalar() : "";
        if (k != "arena" && k != "layouts")
          ThrowConfigError(where + "." + k, "unknown key (want arena, layouts)");
      }
    if (n.IsMap() && n["arena"]) {
      if (!n["arena"].IsMap()) ThrowConfigError(where + ".arena", "must be a map of arena keys");
      ApplyArena(&f.arena, n["arena"], where);
    }
    if (n.IsMap() && n["layouts"]) {
      if (!n["layouts"].IsScalar())
        ThrowConfigError(where + ".layouts", "must be a layout file's path");
      const std::filesystem::path p(n["layouts"].Scalar());
      f.layout_file = p.is_absolute() ? p.string() : (std::filesystem::path(dir) / p).string();
      f.layouts = LoadLayouts(f.arena, f.layout_file);
    } else {
      // A world that cannot make a layout fails here, not half-way through an evaluation.
      try {
        (void)GenerateLayout(f.arena, SuiteSeed(f.name, EvalSplit::kValidation, 0));
      } catch (const std::runtime_error& e) {
        ThrowConfigError(where, e.what());
      }
    }
    for (const SuiteFamily& other : suite.families)
      if (other.name == f.name) ThrowConfigError(where, "a second family of this name");
    suite.families.push_back(std::move(f));
  }
  return suite;
}

Suite LoadSuite(const ArenaDef& base, const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowConfigError(path, "cannot open the suite file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseSuite(base, ss.str(), path, std::filesystem::path(path).parent_path().string());
}

uint64_t SuiteSeed(const std::string& family, EvalSplit split, int k) {
  return MixSeed(SplitSeed(split, k), Fnv1a(family), 0x5355495445ull /* "SUITE" */);
}

const SuiteFamily& FindFamily(const Suite& suite, const std::string& name,
                              const std::string& origin) {
  std::string names;
  for (const SuiteFamily& f : suite.families) {
    if (f.name == name) return f;
    names += (names.empty() ? "" : ", ") + f.name;
  }
  throw ConfigError("family '" + name + "': " + origin + " has " + names);
}

EpisodeStats PlaySuiteEpisode(Arena& arena, Controller& controller, const SuiteFamily& family,
                              EvalSplit split, int k) {
  const uint64_t seed = SuiteSeed(family.name, split, k);
  if (family.layouts.empty()) return PlayEpisode(arena, controller, seed, {}, k);
  const Layout& l = family.layouts[size_t(k) % family.layouts.size()].layout;
  return PlayEpisode(arena, controller, JitterStarts(family.arena, l, seed), seed, {}, k);
}

std::vector<EpisodeStats> SuiteEpisodes(const SuiteFamily& family, Controller& controller,
                                        int episodes, EvalSplit split) {
  std::vector<EpisodeStats> out;
  Arena arena(family.arena);
  for (int k = 0; k < episodes; ++k)
    out.push_back(PlaySuiteEpisode(arena, controller, family, split, k));
  return out;
}

EvalMetrics EvaluateOnSuite(const Suite& suite, Controller& controller, int episodes,
                            EvalSplit split) {
  const int n = int(suite.families.size());
  const int each = std::max(1, (episodes + n - 1) / std::max(1, n));
  std::vector<EpisodeStats> all;
  for (const SuiteFamily& f : suite.families) {
    const auto eps = SuiteEpisodes(f, controller, each, split);
    all.insert(all.end(), eps.begin(), eps.end());
  }
  return Summarise(all);
}

SuiteReport CompareOnSuite(const Suite& suite, Controller& policy, const OracleDef* oracle,
                           int episodes, EvalSplit split) {
  SuiteReport r;
  r.episodes_per_family = episodes > 0 ? episodes : suite.episodes;
  std::vector<EpisodeStats> all, all_oracle;
  for (const SuiteFamily& f : suite.families) {
    SuiteFamilyReport fr;
    fr.name = f.name;
    const auto eps = SuiteEpisodes(f, policy, r.episodes_per_family, split);
    fr.policy = Summarise(eps);
    all.insert(all.end(), eps.begin(), eps.end());
    if (oracle) {
      Oracle o(f.arena, *oracle);
      const auto oeps = SuiteEpisodes(f, o, r.episodes_per_family, split);
      fr.oracle = Summarise(oeps);
      all_oracle.insert(all_oracle.end(), oeps.begin(), oeps.end());
    }
    if (r.worst_family.empty() || fr.policy.achievement_rate < r.worst_achievement_rate)
      r.worst_family = f.name, r.worst_achievement_rate = fr.policy.achievement_rate;
    r.families.push_back(std::move(fr));
  }
  r.policy = Summarise(all);
  if (oracle) r.oracle = Summarise(all_oracle);
  return r;
}

}  // namespace ddq
