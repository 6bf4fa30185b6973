#include "learner/replay.h"

#include <gtest/gtest.h>

#include <cstring>
#include <set>

namespace ddq {
namespace {

void AddTagged(ReplayBuffer& rb, float tag) {
  float obs[kObsDim], next[kObsDim];
  for (int k = 0; k < kObsDim; ++k) obs[k] = tag, next[k] = tag + 0.5f;
  StaticRectSet rects{};
  rects[0].center.x = tag;
  rb.Add(obs, int(tag) % 9, -tag, next, false, rects);
}

TEST(Replay, RingKeepsTheNewestCapacityTransitions) {
  ReplayBuffer rb(5);
  for (int t = 0; t < 3; ++t) AddTagged(rb, float(t));
  EXPECT_EQ(rb.size(), 3);
  for (int t = 3; t < 12; ++t) AddTagged(rb, float(t));
  EXPECT_EQ(rb.size(), 5);
  EXPECT_EQ(rb.added(), 12u);
  // Only the newest five (7..11) can be sampled, each with its own fields intact.
  Rng rng(1);
  Batch b;
  rb.Sample(500, rng, &b);
  std::set<float> seen;
  for (int j = 0; j < b.size(); ++j) {
    const float tag = b.obs[size_t(j) * kObsDim];
    EXPECT_GE(tag, 7.0f);
    EXPECT_LE(tag, 11.0f);
    EXPECT_EQ(b.next_obs[size_t(j) * kObsDim + 29], tag + 0.5f);
    EXPECT_EQ(b.reward[j], -tag);
    EXPECT_EQ(b.action[j], int(tag) % 9);
    EXPECT_EQ(rb.rects(int(b.index[j]))[0].center.x, tag);
    seen.insert(tag);
  }
  EXPECT_EQ(seen.size(), 5u);  // uniform sampling reaches every slot
}

// A checkpoint written before layouts had a variable number of obstacles (REP1: two boxes and
// exactly two obstacles per slot) restores, its rectangles in the first slots and the rest
// absent, so a run resumed across the change keeps its replay.
TEST(Replay, RestoresTheTwoObstacleFormatOfOlderCheckpoints) {
  ReplayBuffer rb(3);
  for (int t = 0; t < 3; ++t) {
    float obs[kObsDim] = {}, next[kObsDim] = {};
    StaticRectSet rects{};
    for (int r = 0; r < kNumBoxes + 2; ++r)
      rects[size_t(r)] = {{float(t), float(r)}, {0.1f, 0.2f}, 0.5f};
    rb.Add(obs, t, -1, next, false, rects);
  }
  const std::string v2 = rb.Serialize();
  const size_t rect_bytes = 3 * sizeof(StaticRectSet);
  std::string v1 = v2.substr(0, v2.size() - rect_bytes);
  const uint32_t magic_v1 = 0x31504552;  // "REP1"
  std::memcpy(&v1[0], &magic_v1, 4);
  for (int slot = 0; slot < 3; ++slot)
    v1.append(v2.data() + (v2.size() - rect_bytes) + size_t(slot) * sizeof(StaticRectSet),
              (kNumBoxes + 2) * sizeof(Obb));
  ReplayBuffer restored(3);
  restored.Restore(v1);
  EXPECT_EQ(restored.Serialize(), v2);
  EXPECT_FALSE(Present(restored.rects(1)[kNumBoxes + 2]));
  EXPECT_EQ(restored.rects(2)[kNumBoxes + 1].center.y, 3.0f);
  v1[1] = 'X';
  EXPECT_THROW(restored.Restore(v1), std::runtime_error);
}

// Regression (tests/fuzz, fuzz_checkpoint): a checkpoint whose replay held action -1832808004
// was restored, and the first Q update threw std::out_of_range out of the trainer.
TEST(Replay, CheckRefusesAnActionOutsideTheNetworksOutputs) {
  ReplayBuffer rb(4);
  for (int t = 0; t < 3; ++t) AddTagged(rb, float(t));
  EXPECT_EQ(rb.Check(9), "");
  EXPECT_NE(rb.Check(2), "");  // the third transition's action is 2
  std::string bytes = rb.Serialize();
  // The action column sits before the rectangles at the end; put -5 in slot 0's action.
  const size_t action0 = bytes.size() - 4 * sizeof(StaticRectSet) - 4 * sizeof(int32_t);
  const int32_t bad = -5;
  std::memcpy(&bytes[action0], &bad, sizeof(bad));
  ReplayBuffer restored(4);
  restored.Restore(bytes);
  EXPECT_NE(restored.Check(9).find("action -5"), std::string::npos) << restored.Check(9);
}

TEST(Replay, SerializeRestoresExactlyAndRefusesMismatch) {
  ReplayBuffer a(7);
  for (int t = 0; t < 10; ++t) AddTagged(a, float(t));
  ReplayBuffer b(7);
  b.Restore(a.Serialize());
  EXPECT_EQ(b.Serialize(), a.Serialize());
  EXPECT_EQ(b.size(), 7);
  Rng r1(4), r2(4);
  Batch x, y;
  a.Sample(20, r1, &x);
  b.Sample(20, r2, &y);
  EXPECT_EQ(x.obs, y.obs);
  ReplayBuffer wrong(8);
  EXPECT_THROW(wrong.Restore(a.Serialize()), std::runtime_error);
  const std::string bytes = a.Serialize();
  EXPECT_THROW(b.Restore(bytes.substr(0, bytes.size() - 3)), std::runtime_error);
  EXPECT_THROW(b.Restore(bytes + "x"), std::runtime_error);
}

TEST(Replay, SerializedBytesIsTheSerializedSize) {
  for (int cap : {1, 5, 37}) {
    ReplayBuffer rb(cap);
    for (int t = 0; t < 3; ++t) AddTagged(rb, float(t));
    EXPECT_EQ(rb.Serialize().size(), ReplayBuffer::SerializedBytes(cap)) << cap;
  }
}

}  // namespace
}  // namespace ddq

namespace ddq {
namespace {

TEST(Replay, AppendFromMergesAnotherBufferOldestFirst) {
  const StaticRectSet rects{};
  float obs[kObsDim] = {}, next[kObsDim] = {};
  ReplayBuffer a(4), b(3);
  for (int k = 0; k < 5; ++k) {  // b wraps: it holds 2, 3, 4
    obs[0] = float(k);
    b.Add(obs, k % 2, float(k), next, false, rects);
  }
  obs[0] = 9;
  a.Add(obs, 0, 9.0f, next, true, rects);
  a.AppendFrom(b);
  ASSERT_EQ(a.size(), 4);
  EXPECT_EQ(a.obs(0)[0], 9.0f);
  EXPECT_EQ(a.obs(1)[0], 2.0f);
  EXPECT_EQ(a.obs(3)[0], 4.0f);
  a.AppendFrom(b);  // full: the oldest (9, then the first 2 and 3) are overwritten in turn
  EXPECT_EQ(a.obs(0)[0], 2.0f);
  EXPECT_EQ(a.obs(2)[0], 4.0f);
  a.Clear();
  EXPECT_EQ(a.size(), 0);
}

}  // namespace
}  // namespace ddq
