#include "core/report/render.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/sim/arena.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

TEST(Render, WritesAPngWithTrajectories) {
  const ArenaDef d = DefaultArenaDef();
  Arena arena(d);
  arena.set_record(true);
  arena.Reset(3);
  float r[kNumRobots];
  const int act[kNumRobots] = {1, 3, 5};
  while (!arena.Step(act, r)) {
  }
  EXPECT_EQ(arena.trajectory().size(), size_t(1 + d.episode_steps * d.substeps));
  const std::string path = ddq::testing::ScratchDir() + "/ddq_render_test.png";
  RenderEpisodePng(d, arena.layout(), arena.trajectory(), path, {100, "test"});
  std::ifstream in(path, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  in.seekg(0, std::ios::end);
  EXPECT_GT(in.tellg(), 2000);
}

TEST(Render, UnwritablePathIsAnError) {
  const ArenaDef d = DefaultArenaDef();
  Arena arena(d);
  arena.Reset(3);
  EXPECT_THROW(RenderEpisodePng(d, arena.layout(), {}, "/nonexistent-dir/x.png"),
               std::runtime_error);
}

}  // namespace
}  // namespace ddq
