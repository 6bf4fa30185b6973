// Crash-proof receive: every topic's reader, training and robot, fed malformed CDR
// by a foreign writer that knows only the type name: a bad encapsulation, a truncated sample, a
// bool byte of 2, a huge sequence or string length, and random bytes. Each is dropped and
// counted (Reader::malformed), none is handed on, the process lives, and an honest writer's
// sample after them still arrives.
// Domains 164-172, loopback only.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <functional>
#include <random>
#include <thread>

#include "BoolPubSubTypes.h"
#include "BridgeStatusPubSubTypes.h"
#include "LayoutPubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "TwistPubSubTypes.h"
#include "core/dds/dds.h"
#include "trainingPubSubTypes.h"

namespace ddq {
namespace {

using Bytes = std::vector<uint8_t>;
using eprosima::fastrtps::rtps::SerializedPayload_t;

DdsDef TestDomain(int domain) {
  DdsDef d;  // the local profile: shared memory and loopback only
  d.domain = domain;
  return d;
}

// A type that writes whatever bytes it is given, under another type's name.
class RawType : public eprosima::fastdds::dds::TopicDataType {
 public:
  explicit RawType(const char* name) {
    setName(name);
    m_typeSize = 1 << 16;
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, SerializedPayload_t* p) override {
    const Bytes& b = *static_cast<Bytes*>(data);
    if (b.size() > p->max_size) p->reserve(uint32_t(b.size()));
    std::memcpy(p->data, b.data(), b.size());
    p->length = uint32_t(b.size());
    return true;
  }
  bool deserialize(SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    const size_t n = static_cast<Bytes*>(data)->size();
    return [n] { return uint32_t(n); };
  }
  void* createData() override { return new Bytes(); }
  void deleteData(void* d) override { delete static_cast<Bytes*>(d); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

template <class PST, class T>
Bytes Serialize(const T& sample) {
  PST type;
  T copy = sample;
  SerializedPayload_t p(type.getSerializedSizeProvider(&copy)());
  EXPECT_TRUE(type.serialize(&copy, &p));
  return Bytes(p.data, p.data + p.length);
}

// The first byte where two serializations differ: the offset of the field that tells them apart.
size_t FirstDifference(const Bytes& a, const Bytes& b) {
  size_t k = 0;
  while (k < a.size() && k < b.size() && a[k] == b[k]) ++k;
  return k;
}

struct Malformed {
  std::vector<Bytes> deterministic;  // each must be refused
  std::vector<Bytes> random;         // each may decode or not; none may crash
};

// The mutations of `good` every topic gets, plus the type-specific ones the caller adds.
Malformed Mutations(const Bytes& good) {
  Malformed m;
  Bytes bad_encapsulation = good;
  bad_encapsulation[0] = 0x7f;
  bad_encapsulation[1] = 0x7f;
  m.deterministic.push_back(bad_encapsulation);
  m.deterministic.push_back(Bytes(good.begin(), good.begin() + 4 + (good.size() - 4) / 2));
  std::mt19937 rng(7);
  for (int k = 0; k < 60; ++k) {
    Bytes r = good;
    const int flips = 1 + int(rng() % 8);
    for (int f = 0; f < flips && r.size() > 4; ++f) r[4 + rng() % (r.size() - 4)] = uint8_t(rng());
    if (k % 3 == 0) r.resize(4 + rng() % (r.size()));
    m.random.push_back(r);
  }
  return m;
}

// A huge uint32 length (a sequence's or a string's) at `offset`.
Bytes WithLength(Bytes b, size_t offset) {
  const uint32_t huge = 0xfffffff0u;
  std::memcpy(b.data() + offset, &huge, 4);
  return b;
}

// Sends every malformed sample, then `good`, on `topic`; the reader refuses each deterministic
// one, lives through the random ones, and takes `good`.
template <class T, class PST>
void Check(int domain, const std::string& topic, dds::Channel c, const T& good_sample, Malformed m,
           const std::function<bool(const T&)>& is_good) {
  dds::Participant reader_side(TestDomain(domain), "victim");
  dds::Reader<T, PST> reader(reader_side, topic, c, 256);
  dds::Participant writer_side(TestDomain(domain), "intruder");
  namespace fdds = eprosima::fastdds::dds;
  fdds::TypeSupport type(new RawType(PST().getName()));
  ASSERT_EQ(type.register_type(writer_side.get()),
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  fdds::Topic* t = writer_side.get()->create_topic(topic, PST().getName(), fdds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(t, nullptr);
  fdds::DataWriterQos wq = dds::WriterQos(c, 256);
  wq.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  fdds::DataWriter* w = writer_side.publisher()->create_datawriter(t, wq);
  ASSERT_NE(w, nullptr);
  for (int k = 0; k < 200 && reader.matched() == 0; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  ASSERT_GT(reader.matched(), 0);
  T out;
  uint64_t taken = 0;
  auto drain = [&] {
    while (reader.Take(&out)) ++taken;
  };
  // One at a time, so each one's fate is seen.
  for (Bytes& b : m.deterministic) {
    const uint64_t before = reader.malformed();
    w->write(&b);
    const auto t0 = std::chrono::steady_clock::now();
    while (reader.malformed() == before &&
           std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(500)) {
      reader.Wait(0.05);
      drain();
    }
  }
  // Fast DDS itself drops a few before any decoder sees them (e.g. an unknown encapsulation on
  // some types): those are gone, not counted. Every other one is counted, and none is handed on.
  EXPECT_GE(reader.malformed() + 1, m.deterministic.size()) << topic;
  EXPECT_GE(reader.malformed(), 1u) << topic;
  EXPECT_EQ(taken, 0u) << topic << ": a malformed sample was handed over";
  for (Bytes& b : m.random) {
    w->write(&b);
    drain();
  }
  // A legitimate writer's sample still arrives: the reader and the process are fine.
  dds::Participant honest(TestDomain(domain), "honest");
  dds::Writer<T, PST> good_writer(honest, topic, c, 10);
  for (int k = 0; k < 200 && good_writer.matched() == 0; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  bool got = false;
  const auto t1 = std::chrono::steady_clock::now();
  while (!got && std::chrono::steady_clock::now() - t1 < std::chrono::seconds(10)) {
    good_writer.Write(good_sample);
    reader.Wait(0.1);
    while (reader.Take(&out)) got = got || is_good(out);
  }
  EXPECT_TRUE(got) << topic << ": a good sample after the bad ones did not arrive";
  writer_side.publisher()->delete_datawriter(w);
  writer_side.get()->delete_topic(t);
}

TEST(MalformedCdr, EpisodeStats) {
  wire::EpisodeStats a, b;
  b.achieved(true);
  const Bytes ga = Serialize<wire::EpisodeStatsPubSubType>(a);
  Malformed m = Mutations(ga);
  Bytes two = ga;
  two[FirstDifference(ga, Serialize<wire::EpisodeStatsPubSubType>(b))] = 2;  // the bool byte
  m.deterministic.push_back(two);
  wire::EpisodeStats good;
  good.episode(77);
  Check<wire::EpisodeStats, wire::EpisodeStatsPubSubType>(
      164, dds::kEpisodesTopic, dds::Channel::kEvents, good, m,
      [](const wire::EpisodeStats& e) { return e.episode() == 77; });
}

TEST(MalformedCdr, Weights) {
  wire::Weights a, b;
  b.layer_sizes({30});
  const Bytes ga = Serialize<wire::WeightsPubSubType>(a);
  Malformed m = Mutations(ga);
  m.deterministic.push_back(
      WithLength(ga, FirstDifference(ga, Serialize<wire::WeightsPubSubType>(b)) & ~size_t(3)));
  wire::Weights good;
  good.version(5);
  Check<wire::Weights, wire::WeightsPubSubType>(
      165, dds::kWeightsTopic, dds::Channel::kWeights, good, m,
      [](const wire::Weights& w) { return w.version() == 5; });
}

TEST(MalformedCdr, TransitionBatch) {
  wire::TransitionBatch a, b;
  b.obs({1.0f});
  const Bytes ga = Serialize<wire::TransitionBatchPubSubType>(a);
  Malformed m = Mutations(ga);
  m.deterministic.push_back(WithLength(
      ga, FirstDifference(ga, Serialize<wire::TransitionBatchPubSubType>(b)) & ~size_t(3)));
  wire::TransitionBatch good;
  good.batch_seq(9);
  Check<wire::TransitionBatch, wire::TransitionBatchPubSubType>(
      166, dds::kTransitionsTopic, dds::Channel::kTransitions, good, m,
      [](const wire::TransitionBatch& t) { return t.batch_seq() == 9; });
}

TEST(MalformedCdr, LearnerStatus) {
  wire::LearnerStatus a, b;
  b.eval_metrics({1.0});
  const Bytes ga = Serialize<wire::LearnerStatusPubSubType>(a);
  Malformed m = Mutations(ga);
  m.deterministic.push_back(WithLength(
      ga, FirstDifference(ga, Serialize<wire::LearnerStatusPubSubType>(b)) & ~size_t(3)));
  wire::LearnerStatus good;
  good.status_seq(11);
  Check<wire::LearnerStatus, wire::LearnerStatusPubSubType>(
      167, dds::kStatusTopic, dds::Channel::kStatus, good, m,
      [](const wire::LearnerStatus& s) { return s.status_seq() == 11; });
}

TEST(MalformedCdr, Twist) {
  geometry_msgs::msg::Twist good;
  good.linear().x(0.25);
  Check<geometry_msgs::msg::Twist, geometry_msgs::msg::TwistPubSubType>(
      168, "rt/robot0/cmd_vel", dds::Channel::kRos2, good,
      Mutations(Serialize<geometry_msgs::msg::TwistPubSubType>(good)),
      [](const geometry_msgs::msg::Twist& t) { return t.linear().x() == 0.25; });
}

TEST(MalformedCdr, PoseStamped) {
  geometry_msgs::msg::PoseStamped a, good;
  const Bytes ga = Serialize<geometry_msgs::msg::PoseStampedPubSubType>(a);
  Malformed m = Mutations(ga);
  // The header's frame_id: a string length after the 8-byte stamp.
  m.deterministic.push_back(WithLength(ga, 4 + 8));
  good.pose().position().x(1.5);
  Check<geometry_msgs::msg::PoseStamped, geometry_msgs::msg::PoseStampedPubSubType>(
      169, "rt/robot0/pose", dds::Channel::kRos2, good, m,
      [](const geometry_msgs::msg::PoseStamped& p) { return p.pose().position().x() == 1.5; });
}

TEST(MalformedCdr, Bool) {
  std_msgs::msg::Bool f, t;
  t.data(true);
  const Bytes gf = Serialize<std_msgs::msg::BoolPubSubType>(f);
  Malformed m = Mutations(gf);
  Bytes two = gf;
  two[FirstDifference(gf, Serialize<std_msgs::msg::BoolPubSubType>(t))] = 2;
  m.deterministic.push_back(two);
  Check<std_msgs::msg::Bool, std_msgs::msg::BoolPubSubType>(
      170, "rt/estop", dds::Channel::kRos2, t, m,
      [](const std_msgs::msg::Bool& b) { return b.data(); });
}

TEST(MalformedCdr, Layout) {
  ddq_msgs::msg::Layout a, good;
  const Bytes ga = Serialize<ddq_msgs::msg::LayoutPubSubType>(a);
  Malformed m = Mutations(ga);
  m.deterministic.push_back(WithLength(ga, 4 + 8));
  good.field_width(4);
  Check<ddq_msgs::msg::Layout, ddq_msgs::msg::LayoutPubSubType>(
      171, "rt/team0/layout", dds::Channel::kRos2Latched, good, m,
      [](const ddq_msgs::msg::Layout& l) { return l.field_width() == 4; });
}

TEST(MalformedCdr, BridgeStatus) {
  ddq_msgs::msg::BridgeStatus a, good;
  const Bytes ga = Serialize<ddq_msgs::msg::BridgeStatusPubSubType>(a);
  Malformed m = Mutations(ga);
  m.deterministic.push_back(WithLength(ga, 4 + 8));
  good.ticks(3);
  Check<ddq_msgs::msg::BridgeStatus, ddq_msgs::msg::BridgeStatusPubSubType>(
      172, "rt/bridge/status", dds::Channel::kRos2, good, m,
      [](const ddq_msgs::msg::BridgeStatus& s) { return s.ticks() == 3; });
}

TEST(MalformedCdr, APayloadOverTheCapIsRefusedBeforeDecoding) {
  dds::CheckedType<geometry_msgs::msg::TwistPubSubType> capped(16);
  geometry_msgs::msg::Twist t;
  Bytes b = Serialize<geometry_msgs::msg::TwistPubSubType>(t);  // 52 bytes
  SerializedPayload_t p(uint32_t(b.size()));
  std::memcpy(p.data, b.data(), b.size());
  p.length = uint32_t(b.size());
  const uint64_t before = dds::detail::deserialize_failures;
  EXPECT_FALSE(capped.deserialize(&p, &t));
  EXPECT_EQ(dds::detail::deserialize_failures, before + 1);
  dds::CheckedType<geometry_msgs::msg::TwistPubSubType> roomy(1024);
  EXPECT_TRUE(roomy.deserialize(&p, &t));
  EXPECT_EQ(dds::detail::deserialize_failures, before + 1);
  EXPECT_EQ(dds::MaxPayloadBytes(dds::Channel::kRos2), 4u << 20);
}

}  // namespace
}  // namespace ddq
