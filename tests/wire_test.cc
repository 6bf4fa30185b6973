// Both generators (fastddsgen and protoc) run at build time; these tests use their output.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include "snapshot.pb.h"
#include "training.h"
#include "trainingPubSubTypes.h"

namespace {

TEST(Wire, EpisodeStatsRoundTripsThroughCdr) {
  ddq::wire::EpisodeStats in;
  in.actor_id(3);
  in.arena_id(7);
  in.episode(123456789012ull);
  in.policy_version(42);
  in.total_reward(-55.25f);
  in.achieved(true);
  in.agent_collisions(1);
  in.object_collisions(4);

  ddq::wire::EpisodeStatsPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&in)());
  ASSERT_TRUE(type.serialize(&in, &payload));
  ddq::wire::EpisodeStats out;
  ASSERT_TRUE(type.deserialize(&payload, &out));
  EXPECT_EQ(out, in);
  EXPECT_EQ(out.episode(), 123456789012ull);
  EXPECT_FLOAT_EQ(out.total_reward(), -55.25f);
  EXPECT_TRUE(out.achieved());
}

TEST(Wire, SnapshotTensorRoundTripsThroughProtobuf) {
  ddq::pb::Snapshot in;
  in.set_version(9);
  in.set_algorithm("ddq");
  auto* t = in.add_q_network();
  t->set_name("q.0.weight");
  t->add_shape(64);
  t->add_shape(30);
  for (int i = 0; i < 64 * 30; ++i) t->add_data(0.001f * i);
  const std::string bytes = in.SerializeAsString();
  ddq::pb::Snapshot out;
  ASSERT_TRUE(out.ParseFromString(bytes));
  EXPECT_EQ(out.version(), 9u);
  ASSERT_EQ(out.q_network_size(), 1);
  EXPECT_EQ(out.q_network(0).data_size(), 64 * 30);
  EXPECT_FLOAT_EQ(out.q_network(0).data(100), 0.1f);
  // A truncated message does not parse into the same thing.
  ddq::pb::Snapshot cut;
  EXPECT_FALSE(cut.ParseFromString(bytes.substr(0, bytes.size() / 2)) &&
               cut.q_network_size() == 1 && cut.q_network(0).data_size() == 64 * 30);
}

}  // namespace
