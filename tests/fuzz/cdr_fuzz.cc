// fuzz_cdr: every training and robot-side wire type's CDR decoder, through the same
// dds::CheckedType wrapper a reader uses (payload cap, exceptions caught), then the checks and
// decoders the receiving role runs on a sample that decoded. A decoded sample must serialize
// again and decode once more: a decoder that accepts what the encoder cannot write is a bug.
// Input: one byte picking the type (fuzz_common.h), then the payload. No DDS participant.
#include <cstring>

#include "BoolPubSubTypes.h"
#include "BridgeStatusPubSubTypes.h"
#include "LayoutPubSubTypes.h"
#include "PosePubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "RobotStatusPubSubTypes.h"
#include "TwistPubSubTypes.h"
#include "bridge/bridge_core.h"
#include "bridge/ros2_inputs.h"
#include "core/config/arena_def.h"
#include "core/dds/codec.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/observation/observation.h"
#include "core/policy/q_policy.h"
#include "tests/fuzz/fuzz_common.h"
#include "trainingPubSubTypes.h"

namespace ddq::fuzz {
namespace {

using eprosima::fastrtps::rtps::SerializedPayload_t;

// Decodes through CheckedType as a reader of `channel` would; true when the sample decoded.
// Then the round trip: serialize what was decoded, and decode that again.
template <class PST, class T>
bool Decode(const uint8_t* data, size_t size, dds::Channel channel, T* out) {
  static dds::CheckedType<PST> type(dds::MaxPayloadBytes(channel));
  SerializedPayload_t p{uint32_t(size)};
  if (size) std::memcpy(p.data, data, size);
  p.length = uint32_t(size);
  if (!type.deserialize(&p, out)) return false;
  SerializedPayload_t again(type.getSerializedSizeProvider(out)());
  if (!type.serialize(out, &again)) __builtin_trap();
  T copy;
  if (!type.deserialize(&again, &copy)) __builtin_trap();
  return true;
}

void TransitionBatch(const uint8_t* data, size_t size) {
  static const int num_actions = DefaultArenaDef().NumActions();
  wire::TransitionBatch b;
  if (!Decode<wire::TransitionBatchPubSubType>(data, size, dds::Channel::kTransitions, &b)) return;
  if (!CheckTransitionBatch(b, num_actions).empty()) return;
  ExperienceBatch out;
  DecodeBatch(b, &out);
}

void Weights(const uint8_t* data, size_t size) {
  wire::Weights w;
  if (!Decode<wire::WeightsPubSubType>(data, size, dds::Channel::kWeights, &w)) return;
  // As an actor with the default network checks it.
  static const std::vector<int> expected =
      QLayerSizes(LearnerDef(), DefaultArenaDef().NumActions());
  (void)CheckWeights(w, expected);
  // And against its own (small) shape, so a checksum-valid sample reaches the network load and
  // the bridge's finite check without the fuzzer having to grow 7,000 parameters.
  const auto& sizes = w.layer_sizes();
  if (sizes.size() < 2 || sizes.size() > 4) return;
  std::vector<int> own;
  for (uint32_t s : sizes) {
    if (s < 1 || s > 64) return;
    own.push_back(int(s));
  }
  if (!CheckWeights(w, own).empty()) return;
  Rng rng(0);
  nn::Mlp net(own, rng);
  MlpFromWeights(w, &net);
  (void)AllFinite(net);
}

void EpisodeStats(const uint8_t* data, size_t size) {
  wire::EpisodeStats e;
  if (!Decode<wire::EpisodeStatsPubSubType>(data, size, dds::Channel::kEvents, &e)) return;
  if (!CheckEpisodeStats(e).empty()) return;
  EpisodeReport r;
  DecodeEpisode(e, &r);
}

void LearnerStatus(const uint8_t* data, size_t size) {
  wire::LearnerStatus s;
  if (!Decode<wire::LearnerStatusPubSubType>(data, size, dds::Channel::kStatus, &s)) return;
  if (!CheckLearnerStatus(s).empty()) return;
  (void)LearnerStateName(s.state());
}

void PoseStamped(const uint8_t* data, size_t size) {
  geometry_msgs::msg::PoseStamped p;
  if (!Decode<geometry_msgs::msg::PoseStampedPubSubType>(data, size, dds::Channel::kRos2, &p))
    return;
  static const ArenaDef arena = DefaultArenaDef();
  RobotPose pose;
  (void)PoseFromMessage(p, arena.field_width, arena.field_height, &pose);
}

void Layout(const uint8_t* data, size_t size) {
  ddq_msgs::msg::Layout m;
  if (!Decode<ddq_msgs::msg::LayoutPubSubType>(data, size, dds::Channel::kRos2Latched, &m)) return;
  FieldLayout f;
  if (!LayoutFromMessage(m, &f).empty()) return;
  LidarScene scene(f.rects);  // what the bridge builds from a layout it takes
}

// Types that a role only decodes (the bridge's inputs std_msgs/Bool, the twin's Twist) or that
// only monitoring tools read (the bridge's status): the decoder and the round trip.
template <class PST, class T>
void DecodeOnly(const uint8_t* data, size_t size) {
  T t;
  (void)Decode<PST>(data, size, dds::Channel::kRos2, &t);
}

}  // namespace
}  // namespace ddq::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ddq::fuzz;
  if (size < 1) return 0;
  const uint8_t* p = data + 1;
  const size_t n = size - 1;
  switch (data[0] % kCdrTypes) {
    case kTransitionBatch:
      TransitionBatch(p, n);
      break;
    case kWeights:
      Weights(p, n);
      break;
    case kEpisodeStats:
      EpisodeStats(p, n);
      break;
    case kLearnerStatus:
      LearnerStatus(p, n);
      break;
    case kBool:
      DecodeOnly<std_msgs::msg::BoolPubSubType, std_msgs::msg::Bool>(p, n);
      break;
    case kTwist:
      DecodeOnly<geometry_msgs::msg::TwistPubSubType, geometry_msgs::msg::Twist>(p, n);
      break;
    case kPose:
      DecodeOnly<geometry_msgs::msg::PosePubSubType, geometry_msgs::msg::Pose>(p, n);
      break;
    case kPoseStamped:
      PoseStamped(p, n);
      break;
    case kLayout:
      Layout(p, n);
      break;
    case kRobotStatus:
      DecodeOnly<ddq_msgs::msg::RobotStatusPubSubType, ddq_msgs::msg::RobotStatus>(p, n);
      break;
    case kBridgeStatus:
      DecodeOnly<ddq_msgs::msg::BridgeStatusPubSubType, ddq_msgs::msg::BridgeStatus>(p, n);
      break;
    default:
      break;
  }
  return 0;
}
