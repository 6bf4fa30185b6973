#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>

#include "core/config/run_config.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

// Runs `fn` and returns the ConfigError message ("" if none was thrown).
template <class Fn>
std::string ErrorOf(Fn&& fn) {
  try {
    fn();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DefaultsAreThePapers) {
  const DdqConfig cfg = LoadConfig("", {});
  EXPECT_EQ(cfg.arena.field_width, 4.0);
  EXPECT_EQ(cfg.arena.field_height, 3.0);
  EXPECT_EQ(cfg.arena.episode_steps, 35);
  EXPECT_EQ(cfg.arena.robot_diameter, 0.08);
  EXPECT_EQ(cfg.arena.obstacle_gap, 0.90);
  EXPECT_EQ(cfg.arena.NumActions(), 17);  // zero + 8 directions x 2 magnitudes
}

TEST(Config, SetOverridesAField) {
  const DdqConfig cfg =
      LoadConfig("", {"arena.max_speed=0.25", "run.seed=42", "arena.lidar=box2d"});
  EXPECT_EQ(cfg.arena.max_speed, 0.25);
  EXPECT_EQ(cfg.run.seed, 42u);
  EXPECT_EQ(cfg.arena.lidar, LidarMethod::kBox2d);
}

TEST(Config, UnknownKeyIsNamed) {
  const std::string e = ErrorOf([] { LoadConfig("", {"arena.max_sped=0.2"}); });
  EXPECT_NE(e.find("'arena.max_sped'"), std::string::npos) << e;
  const std::string s = ErrorOf([] { LoadConfig("", {"arenx.max_speed=0.2"}); });
  EXPECT_NE(s.find("'arenx.max_speed'"), std::string::npos) << s;
}

TEST(Config, OutOfRangeAndBadTypesAreNamed) {
  std::string e = ErrorOf([] { LoadConfig("", {"arena.max_speed=-1"}); });
  EXPECT_NE(e.find("'arena.max_speed'"), std::string::npos) << e;
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
  e = ErrorOf([] { LoadConfig("", {"arena.episode_steps=3.5"}); });
  EXPECT_NE(e.find("'arena.episode_steps'"), std::string::npos) << e;
  e = ErrorOf([] { LoadConfig("", {"arena.max_speed=fast"}); });
  EXPECT_NE(e.find("not a finite number"), std::string::npos) << e;
  e = ErrorOf([] { LoadConfig("", {"arena.max_speed=nan"}); });
  EXPECT_NE(e.find("not a finite number"), std::string::npos) << e;
  e = ErrorOf([] { LoadConfig("", {"arena.lidar=sonar"}); });
  EXPECT_NE(e.find("'arena.lidar'"), std::string::npos) << e;
  e = ErrorOf([] { LoadConfig("", {"run.seed=-3"}); });
  EXPECT_NE(e.find("'run.seed'"), std::string::npos) << e;
  e = ErrorOf([] { LoadConfig("", {"arena.max_speed"}); });
  EXPECT_NE(e.find("section.key=value"), std::string::npos) << e;
}

TEST(Config, CrossFieldChecksNameTheKey) {
  // One substep lets two robots at top speed close 0.24 m, more than a robot diameter.
  std::string e = ErrorOf([] { LoadConfig("", {"arena.substeps=1"}); });
  EXPECT_NE(e.find("'arena.substeps'"), std::string::npos) << e;
  EXPECT_NE(e.find("tunnel"), std::string::npos) << e;
  e = ErrorOf([] { LoadConfig("", {"arena.min_box_distance=3", "arena.max_box_distance=2"}); });
  EXPECT_NE(e.find("'arena.min_box_distance'"), std::string::npos) << e;
}

TEST(Config, YamlFileErrors) {
  const std::string path = ddq::testing::ScratchDir() + "/ddq_config_test.yaml";
  auto write = [&](const std::string& text) { std::ofstream(path) << text; };
  write("arena:\n  max_speed: 0.2\nrun:\n  seed: 9\n");
  DdqConfig cfg = LoadConfig(path, {"run.seed=10"});
  EXPECT_EQ(cfg.arena.max_speed, 0.2);
  EXPECT_EQ(cfg.run.seed, 10u);  // --set wins over the file
  write("arena:\n  max_speed: 0.2\n  bogus: 1\n");
  std::string e = ErrorOf([&] { LoadConfig(path, {}); });
  EXPECT_NE(e.find("'arena.bogus'"), std::string::npos) << e;
  EXPECT_NE(e.find(path), std::string::npos) << e;
  write("nosuchsection:\n  a: 1\n");
  e = ErrorOf([&] { LoadConfig(path, {}); });
  EXPECT_NE(e.find("'nosuchsection'"), std::string::npos) << e;
  write("arena:\n  max_speed: [1, 2]\n");
  e = ErrorOf([&] { LoadConfig(path, {}); });
  EXPECT_NE(e.find("'arena.max_speed'"), std::string::npos) << e;
  write("arena: {max_speed: 0.2\n");
  e = ErrorOf([&] { LoadConfig(path, {}); });
  EXPECT_NE(e.find("YAML syntax error"), std::string::npos) << e;
  e = ErrorOf([&] { LoadConfig("/nonexistent/ddq.yaml", {}); });
  EXPECT_NE(e.find("/nonexistent/ddq.yaml"), std::string::npos) << e;
  // Regression (tests/fuzz, fuzz_yaml): a key that is a list or a map, as a section or as a
  // field, threw YAML::TypedBadConversion instead of a ConfigError.
  for (const char* text : {"? [arena]\n: 1\n", "arena:\n  ? {a: 1}\n  : 2\n"}) {
    e = ErrorOf([&] { LoadConfigText(text, "k.yaml"); });
    EXPECT_NE(e.find("a key must be a plain name"), std::string::npos) << text << ": " << e;
  }
}

TEST(Config, ResolvedYamlRoundTrips) {
  const DdqConfig a =
      LoadConfig("", {"arena.max_speed=0.27", "run.arenas=5", "oracle.lookahead=0.3"});
  const std::string yaml = ConfigToYaml(a, true);
  const std::string path = ddq::testing::ScratchDir() + "/ddq_resolved.yaml";
  std::ofstream(path) << yaml;
  const DdqConfig b = LoadConfig(path, {});
  EXPECT_EQ(ConfigToYaml(b, false), ConfigToYaml(a, false));
  EXPECT_EQ(b.arena.max_speed, 0.27);
  EXPECT_EQ(b.run.arenas, 5);
}

TEST(Config, PaperConfigLoads) {
  const DdqConfig cfg = LoadConfig(DDQ_SOURCE_DIR "/configs/paper.yaml", {});
  EXPECT_EQ(cfg.arena.episode_steps, 35);
}

// configs/paper_exact.yaml differs from the defaults only where the project departs from the
// paper, and turns every such departure off.
TEST(Config, PaperExactConfigTurnsEveryDepartureOff) {
  const DdqConfig p = LoadConfig(DDQ_SOURCE_DIR "/configs/paper_exact.yaml", {});
  // The paper's reward, and nothing else in the learning signal.
  EXPECT_EQ(p.arena.hold_bonus, 0);
  EXPECT_EQ(p.arena.penalty_scale, 1);
  EXPECT_EQ(p.arena.proximity_penalty, 0);
  EXPECT_EQ(p.arena.box_proximity_penalty, 0);
  EXPECT_EQ(p.arena.obstacle_collision_penalty, 0);
  EXPECT_EQ(p.arena.wall_collision_penalty, 0);
  EXPECT_EQ(p.arena.agent_collision_penalty, 1);
  EXPECT_EQ(p.arena.object_collision_penalty, 1);
  // Its networks, rates and planning.
  EXPECT_EQ(p.learner.q_layers, 1);
  EXPECT_EQ(p.learner.q_hidden, 64);
  EXPECT_EQ(p.learner.model_layers, 1);
  EXPECT_EQ(p.learner.model_hidden, 16);
  EXPECT_EQ(p.learner.learning_rate, 0.01);
  EXPECT_EQ(p.learner.learning_rate_decay_episodes, 0);
  EXPECT_EQ(p.learner.imagined_fraction, 1.0);
  EXPECT_EQ(p.learner.discount, 0.9);
  // The defaults do depart on each of these (else the file would not be needed).
  const DdqConfig d = LoadConfig("", {});
  EXPECT_GT(d.arena.hold_bonus, 0);
  EXPECT_GT(d.learner.q_layers, 1);
  EXPECT_GT(d.learner.learning_rate_decay_episodes, 0);
  EXPECT_LT(d.learner.imagined_fraction, 1.0);
}

std::map<std::string, std::string> KeysOf(const std::string& yaml) {
  const auto entries = ConfigEntries(yaml);
  return {entries.begin(), entries.end()};
}

// The oldest config stored with results (docs/results/study30k, 2026-12-12) against today's
// schema: every key it lacks, outside the deployment sections, is listed with what its
// absence meant, and a stored config without them loads with those values.
TEST(Config, EveryLaterKeySaysWhatItsAbsenceMeant) {
  std::ifstream f(DDQ_SOURCE_DIR "/tests/data/stored_config_2026-12-12.yaml");
  ASSERT_TRUE(f) << "fixture missing";
  const std::string oldest((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto old_keys = KeysOf(oldest);
  const auto now_keys = KeysOf(ConfigToYaml(LoadConfig("", {})));
  ASSERT_GT(old_keys.size(), 50u);
  std::set<std::string> listed;
  for (const LaterKey& k : LaterConfigKeys()) {
    EXPECT_TRUE(now_keys.count(k.key)) << k.key << " is listed but is not in the schema";
    EXPECT_FALSE(old_keys.count(k.key))
        << k.key << " is listed but the oldest stored config has it";
    EXPECT_TRUE(listed.insert(k.key).second) << k.key << " is listed twice";
  }
  for (const auto& [key, value] : now_keys) {
    // Deployment sections, the twin and the bridge (not part of a training run), take today's
    // defaults.
    if (old_keys.count(key) || key.rfind("dds.", 0) == 0 || key.rfind("service.", 0) == 0 ||
        key.rfind("twin.", 0) == 0 || key.rfind("bridge.", 0) == 0)
      continue;
    EXPECT_TRUE(listed.count(key))
        << key << " was added after the first stored configs: add it to "
        << "LaterConfigKeys() with the value that reproduces a run without it";
  }
  const auto loaded = KeysOf(ConfigToYaml(LoadStoredConfig(oldest, "fixture")));
  int differs_from_today = 0;
  for (const LaterKey& k : LaterConfigKeys()) {
    if (!k.when_absent) {
      EXPECT_EQ(loaded.at(k.key), now_keys.at(k.key)) << k.key;
      continue;
    }
    const auto want =
        KeysOf(ConfigToYaml(LoadConfig("", {std::string(k.key) + "=" + k.when_absent})));
    EXPECT_EQ(loaded.at(k.key), want.at(k.key)) << k.key;
    differs_from_today += loaded.at(k.key) != now_keys.at(k.key);
  }
  EXPECT_GT(differs_from_today, 0);  // otherwise the test shows nothing
  // What the file does say is kept.
  for (const auto& [key, value] : old_keys) EXPECT_EQ(loaded.at(key), value) << key;
}

}  // namespace
}  // namespace ddq
