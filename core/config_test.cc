#include "core/run_config.h"

#include <gtest/gtest.h>

#include <fstream>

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
  const DdqConfig cfg = LoadConfig("", {"arena.max_speed=0.25", "run.seed=42", "arena.lidar=box2d"});
  EXPECT_EQ(cfg.arena.max_speed, 0.25);
  EXPECT_EQ(cfg.run.seed, 42u);
  EXPECT_EQ(cfg.arena.lidar, "box2d");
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
  const std::string path = ::testing::TempDir() + "/ddq_config_test.yaml";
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
}

TEST(Config, ResolvedYamlRoundTrips) {
  const DdqConfig a = LoadConfig("", {"arena.max_speed=0.27", "run.arenas=5", "oracle.lookahead=0.3"});
  const std::string yaml = ConfigToYaml(a, true);
  const std::string path = ::testing::TempDir() + "/ddq_resolved.yaml";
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

}  // namespace
}  // namespace ddq
