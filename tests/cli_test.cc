// End-to-end tests of the ddq program: each command runs with a budget of seconds.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace {

struct Result {
  int exit_code;
  std::string out;  // stdout
  std::string err;  // stderr
};

Result Ddq(const std::string& args) {
  const std::string err_path = ::testing::TempDir() + "/ddq_cli_stderr.txt";
  const std::string cmd = std::string(DDQ_BINARY_DIR) + "/bin/ddq " + args + " 2>" + err_path;
  FILE* pipe = popen(cmd.c_str(), "r");
  Result r{-1, "", ""};
  if (pipe == nullptr) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_path);
  r.err.assign(std::istreambuf_iterator<char>(in), {});
  return r;
}

TEST(Cli, OracleJsonHasThePaperMetrics) {
  const Result r = Ddq("oracle --episodes 20 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["episodes"], 20);
  EXPECT_GE(j["achievement_rate"].get<double>(), 0.9);
  EXPECT_TRUE(j.contains("agent_collisions"));
  EXPECT_TRUE(j.contains("object_collisions"));
  EXPECT_LT(j["mean_reward"].get<double>(), 0.0);
}

TEST(Cli, RenderWritesThePng) {
  const std::string png = ::testing::TempDir() + "/ddq_cli_render.png";
  std::remove(png.c_str());
  const Result r = Ddq("render --seed 4 --policy random --out " + png + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["policy"], "random");
  std::ifstream in(png, std::ios::binary);
  EXPECT_TRUE(in.good());
}

TEST(Cli, BadConfigStopsWithTheKeyNamed) {
  Result r = Ddq("oracle --episodes 1 --set arena.max_sped=0.2");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("arena.max_sped"), std::string::npos) << r.err;
  r = Ddq("oracle --episodes 1 --set arena.substeps=1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("arena.substeps"), std::string::npos) << r.err;
  r = Ddq("oracle --config /nonexistent.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/nonexistent.yaml"), std::string::npos) << r.err;
  r = Ddq("oracle --episodes zero");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--episodes"), std::string::npos) << r.err;
}

TEST(Cli, EverySubcommandHasHelp) {
  for (const char* sub : {"oracle", "render", "config", "bench arena"}) {
    const Result r = Ddq(std::string(sub) + " --help");
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.out.find("--"), std::string::npos) << sub;
  }
}

TEST(Cli, BenchArenaReportsTheKeys) {
  const Result r = Ddq("bench arena --arenas 4 --decisions 2000 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"steps_per_second", "raw_steps_per_second", "cost_ratio"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_GT(j[k].get<double>(), 0.0) << k;
  }
}

TEST(Cli, ConfigPrintsTheResolvedYaml) {
  const Result r = Ddq("config --set arena.max_speed=0.25");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("max_speed: 0.25"), std::string::npos) << r.out;
}

}  // namespace
