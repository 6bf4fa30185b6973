#include "core/report/plot.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "core/report/curves.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::string TempPath(const std::string& name) {
  return ddq::testing::ScratchDir() + "/ddq_plot_test_" + std::to_string(::getpid()) + "_" + name;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error thrown";
  return "";
}

// Fig. 13-like data: a noisy rising reward per episode for a few runs of different lengths.
std::vector<Series> RewardCurves() {
  std::vector<Series> runs;
  const int lengths[] = {130000, 100000, 60000};
  for (int r = 0; r < 3; ++r) {
    Series s;
    s.label = "run " + std::to_string(r + 1);
    for (int e = 0; e < lengths[r]; e += 500) {
      s.x.push_back(e);
      s.y.push_back(-210 + 55 * (1 - std::exp(-e / (20000.0 + 15000 * r))) +
                    3 * std::sin(e * 0.001 * (r + 1)));
    }
    runs.push_back(s);
  }
  return runs;
}

TEST(NiceTicks, RoundStepsCoveringTheRange) {
  EXPECT_THAT(NiceTicks(0, 130000, 7),
              ElementsAre(0, 20000, 40000, 60000, 80000, 100000, 120000, 140000));
  EXPECT_THAT(NiceTicks(0, 130000, 5), ElementsAre(0, 50000, 100000, 150000));
  EXPECT_THAT(NiceTicks(-210, -150, 7), ElementsAre(-210, -200, -190, -180, -170, -160, -150));
  EXPECT_THAT(NiceTicks(-210, -150, 5), ElementsAre(-220, -200, -180, -160, -140));
  EXPECT_THAT(NiceTicks(0, 1, 6), ElementsAre(0, 0.2, 0.4, 0.6, 0.8, 1.0));
  EXPECT_THAT(NiceTicks(0.93, 1.0, 8), ElementsAre(0.93, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99, 1.0));
  EXPECT_THAT(NiceTicks(-3, 3, 7), ElementsAre(-3, -2, -1, 0, 1, 2, 3));
}

TEST(NiceTicks, StepsAreOneTwoOrFiveTimesAPowerOfTen) {
  const double ranges[][2] = {{0, 7}, {-1e-3, 4e-3}, {12, 13.7}, {-5e6, 9e6}, {100, 100.5}};
  for (const auto& r : ranges) {
    for (int target = 2; target <= 12; ++target) {
      const std::vector<double> t = NiceTicks(r[0], r[1], target);
      ASSERT_GE(t.size(), 2u);
      EXPECT_LE(t.front(), r[0] + 1e-12);
      EXPECT_GE(t.back(), r[1] - 1e-12);
      const double step = t[1] - t[0];
      const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
      EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 ||
                  std::abs(mantissa - 5) < 1e-6)
          << "step " << step;
      EXPECT_LE(std::abs(int(t.size()) - target), std::max(3, target / 2)) << "target " << target;
    }
  }
}

TEST(NiceTicks, DegenerateAndReversedRanges) {
  EXPECT_EQ(NiceTicks(5, 0, 6), NiceTicks(0, 5, 6));
  const std::vector<double> t = NiceTicks(4, 4, 5);
  ASSERT_GE(t.size(), 2u);
  EXPECT_LT(t.front(), 4);
  EXPECT_GT(t.back(), 4);
  EXPECT_THROW(NiceTicks(0, std::numeric_limits<double>::infinity(), 5), std::invalid_argument);
}

TEST(Plot, WritesAPng) {
  const std::string path = TempPath("fig13.png");
  PlotDef def;
  def.title = "Reward vs episodes";
  def.x_label = "episodes";
  def.y_label = "reward";
  def.hlines = {{"oracle", -160.0}};
  std::vector<Series> runs = RewardCurves();
  runs[1].y[10] = std::numeric_limits<double>::quiet_NaN();  // a gap, not a failure
  runs.push_back({"", {}, {-200, -190, -185}});              // x by index, no legend entry
  WriteLinePlotPng(path, runs, def);
  std::ifstream in(path, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  EXPECT_EQ(std::string(sig, 8), "\x89PNG\r\n\x1a\n");
  in.seekg(0, std::ios::end);
  EXPECT_GT(in.tellg(), 10000);
  EXPECT_LT(in.tellg(), 5000000);
  fs::remove(path);
}

TEST(Plot, SinglePointAndFlatLinesStillDraw) {
  const std::string path = TempPath("flat.png");
  WriteLinePlotPng(path, {{"one", {3}, {7}}}, {});
  WriteLinePlotPng(path, {{"flat", {0, 1, 2}, {0, 0, 0}}}, {});
  EXPECT_GT(fs::file_size(path), 1000u);
  fs::remove(path);
}

TEST(Plot, UnwritablePathIsAnErrorNamingIt) {
  EXPECT_THAT(ErrorOf([] { WriteLinePlotPng("/nonexistent-dir/x.png", RewardCurves(), {}); }),
              HasSubstr("/nonexistent-dir/x.png"));
}

TEST(Plot, NothingToDrawIsAnError) {
  const std::string path = TempPath("empty.png");
  EXPECT_THAT(ErrorOf([&] { WriteLinePlotPng(path, {}, {}); }), HasSubstr("nothing to draw"));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(ErrorOf([&] {
                WriteLinePlotPng(path, {{"a", {}, {}}, {"b", {1}, {nan}}}, {});
              }),
              HasSubstr("nothing to draw"));
  EXPECT_FALSE(fs::exists(path));
}

TEST(Plot, MismatchedSeriesOrBadSizeIsAnError) {
  const std::string path = TempPath("bad.png");
  EXPECT_THAT(ErrorOf([&] {
                WriteLinePlotPng(path, {{"a", {1, 2}, {1, 2, 3}}}, {});
              }),
              HasSubstr("series 'a' has 2 x values and 3 y values"));
  PlotDef tiny;
  tiny.width = 10;
  EXPECT_THAT(ErrorOf([&] { WriteLinePlotPng(path, RewardCurves(), tiny); }), HasSubstr(path));
}

// Width and height from a PNG's IHDR chunk.
std::pair<int, int> PngSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[24] = {};
  in.read(reinterpret_cast<char*>(b), 24);
  if (std::string(reinterpret_cast<char*>(b), 8) != "\x89PNG\r\n\x1a\n") return {0, 0};
  const auto be32 = [&](int o) {
    return (b[o] << 24) | (b[o + 1] << 16) | (b[o + 2] << 8) | b[o + 3];
  };
  return {be32(16), be32(20)};
}

TEST(Plot, StacksPanelsOneUnderAnother) {
  const std::string path = TempPath("stacked.png");
  PlotDef a, b;
  a.width = 900, a.height = 300, b.width = 700, b.height = 250;
  WriteStackedPlotsPng(path, {{RewardCurves(), a}, {{{"x", {}, {1, 2, 3}}}, b}});
  EXPECT_EQ(PngSize(path), (std::pair<int, int>{900, 550}));
  EXPECT_THAT(ErrorOf([&] { WriteStackedPlotsPng(path, {}); }), HasSubstr("no plots"));
  // An empty panel is an error naming the file, as a single plot's is.
  EXPECT_THAT(ErrorOf([&] {
                WriteStackedPlotsPng(path, {{RewardCurves(), a}, {{}, b}});
              }),
              HasSubstr(path));
  fs::remove(path);
}

TEST(Plot, TheTrainingCurveHasRewardAboveAchievementAndIsReplacedWhole) {
  const std::string path = TempPath("curve.png");
  std::vector<EpisodeRecord> history;
  for (int e = 1; e <= 3000; ++e)
    history.push_back({uint64_t(e), -100.0 + e / 50.0, e % 3 == 0, 0, 0});
  std::vector<EvalPoint> evals(3);
  for (int k = 0; k < 3; ++k) {
    evals[k].episode = uint64_t(1000 * (k + 1));
    evals[k].metrics.mean_reward = -80 + 10 * k;
    evals[k].metrics.achievement_rate = 0.3 * k;
  }
  WriteTrainingCurvePng({}, {}, 100, path);  // nothing yet: no picture
  EXPECT_FALSE(fs::exists(path));
  WriteTrainingCurvePng(history, evals, 100, path);
  EXPECT_EQ(PngSize(path), (std::pair<int, int>{1000, 800}));
  EXPECT_FALSE(fs::exists(path + ".tmp.png"));
  fs::remove(path);
}

}  // namespace
}  // namespace ddq
