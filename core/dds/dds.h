// DDS plumbing shared by every role (docs/SERVICE.md): a participant built from the `dds` config
// section (local: shared memory + loopback only; cluster: a Fast DDS discovery server), the
// training topics' names and QoS, and small typed writer/reader wrappers.
//
// Network safety: the local profile never lets traffic leave the machine. UDP is allow-listed
// to 127.0.0.1, discovery goes to loopback peers (and shared memory), and no other interface is
// opened. The cluster profile uses exactly the interfaces the config lists.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <memory>
#include <stdexcept>
#include <string>

#include "core/config/service_def.h"
#include "core/dds/security_choice.h"

namespace ddq::dds {

inline constexpr const char* kTransitionsTopic = "ddq/transitions";
// A learner group's member `member`'s transitions (docs/SCALING.md, "The learner group"): member
// 0's are kTransitionsTopic, so that a group of one is the learner it always was; member m > 0's
// are "ddq/transitions.m<m>".
inline std::string TransitionsTopic(int member) {
  return member == 0 ? std::string(kTransitionsTopic)
                     : std::string(kTransitionsTopic) + ".m" + std::to_string(member);
}
inline constexpr const char* kWeightsTopic = "ddq/weights";
inline constexpr const char* kEpisodesTopic = "ddq/episodes";
inline constexpr const char* kStatusTopic = "ddq/learner_status";

// The four QoS shapes (docs/SERVICE.md, "Wire types and QoS").
enum class Channel {
  kTransitions,  // reliable, KEEP_ALL bounded by `depth`: a slow learner back-pressures actors
  kWeights,      // reliable, transient-local, KEEP_LAST 1: late joiners get the newest at once
  kEvents,       // reliable, KEEP_LAST `depth`: episode stats
  kStatus,       // reliable, volatile, KEEP_LAST 1 (a reader may keep more): the newest counts
  // The robots' ROS 2 topics (docs/TWIN.md), set explicitly because Fast DDS's own writer
  // default (transient-local) would hand a late-joining robot a stale velocity:
  kRos2,         // ROS 2's default: reliable, volatile, KEEP_LAST 10
  kRos2Latched,  // ROS 2's "latched" (transient-local, KEEP_LAST 1): the layout
};
// `nack_ms`: the transitions writer's NACK response delay (dds.transitions_nack_ms).
eprosima::fastdds::dds::DataWriterQos WriterQos(Channel c, int depth, double nack_ms = 5.0);
eprosima::fastdds::dds::DataReaderQos ReaderQos(Channel c, int depth);

// The largest serialized sample a reader of the channel accepts: the training batches and
// weights 64 MiB, everything else 4 MiB. A larger one is dropped before it is decoded.
uint32_t MaxPayloadBytes(Channel c);

namespace detail {
// Counts, on this thread, the samples a CheckedType refused. Fast DDS decodes inside take(), on
// the taking thread; take_next_sample skips a sample that does not decode and goes on to the
// next, so one call may refuse several. Reader::Take counts them by the difference.
inline thread_local uint64_t deserialize_failures = 0;
}  // namespace detail

// A generated PubSubType whose decoder cannot take the process down (docs/SERVICE.md). The
// generated one throws on, e.g., a bool byte that is not 0 or 1 or an unknown encapsulation, and
// Fast DDS lets that escape take(); here every exception, a refused decode and an over-long payload
// is a refused sample.
template <class PubSubType>
class CheckedType : public PubSubType {
 public:
  explicit CheckedType(uint32_t max_payload) : max_payload_(max_payload) {}
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    bool ok = false;
    if (payload && payload->length <= max_payload_) {
      try {
        ok = PubSubType::deserialize(payload, data);
      } catch (...) {
        ok = false;
      }
    }
    if (!ok) ++detail::deserialize_failures;
    return ok;
  }

 private:
  uint32_t max_payload_;
};

class Participant {
 public:
  // Throws std::runtime_error when Fast DDS refuses the participant.
  Participant(const DdsDef& def, const std::string& name);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }
  double transitions_nack_ms() const { return transitions_nack_ms_; }
  // The topic `name` of type PubSubType, registered on first use as a CheckedType that refuses
  // payloads over `max_payload` bytes.
  template <class PubSubType>
  eprosima::fastdds::dds::Topic* GetTopic(const std::string& name, uint32_t max_payload);

 private:
  eprosima::fastdds::dds::Topic* FindOrCreateTopic(const std::string& name,
                                                   eprosima::fastdds::dds::TypeSupport type);
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  double transitions_nack_ms_ = 5.0;
};

template <class PubSubType>
eprosima::fastdds::dds::Topic* Participant::GetTopic(const std::string& name,
                                                     uint32_t max_payload) {
  return FindOrCreateTopic(
      name, eprosima::fastdds::dds::TypeSupport(new CheckedType<PubSubType>(max_payload)));
}

// A typed DataWriter that lives as long as the wrapper (the participant must outlive it).
template <class T, class PubSubType>
class Writer {
 public:
  Writer(Participant& p, const std::string& topic, Channel c, int depth = 1) : p_(p) {
    writer_ = p.publisher()->create_datawriter(p.GetTopic<PubSubType>(topic, MaxPayloadBytes(c)),
                                               WriterQos(c, depth, p.transitions_nack_ms()));
    if (!writer_) throw std::runtime_error("cannot create a DDS writer on " + topic);
  }
  ~Writer() { p_.publisher()->delete_datawriter(writer_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  // False when the sample could not be queued in time (reliable flow control was full).
  bool Write(const T& sample) { return writer_->write(const_cast<T*>(&sample)); }
  int matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus s;
    writer_->get_publication_matched_status(s);
    return s.current_count;
  }
  // Blocks until every matched reliable reader has acknowledged every sample written, or
  // `seconds` (at least 0) pass: true when they all did.
  bool WaitForAcknowledgments(double seconds) {
    const double left = seconds > 0 ? seconds : 0;
    const auto whole = int32_t(left);
    return writer_->wait_for_acknowledgments(
               eprosima::fastrtps::Duration_t(whole, uint32_t((left - whole) * 1e9))) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  eprosima::fastdds::dds::DataWriter* get() const { return writer_; }

 private:
  Participant& p_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

// A typed DataReader polled with Take (no listener threads calling into user code).
template <class T, class PubSubType>
class Reader {
 public:
  Reader(Participant& p, const std::string& topic, Channel c, int depth = 1) : p_(p) {
    reader_ = p.subscriber()->create_datareader(p.GetTopic<PubSubType>(topic, MaxPayloadBytes(c)),
                                                ReaderQos(c, depth));
    if (!reader_) throw std::runtime_error("cannot create a DDS reader on " + topic);
  }
  ~Reader() { p_.subscriber()->delete_datareader(reader_); }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;
  // Takes the next valid data sample into `out`; false when there is none. A sample that does
  // not decode is dropped and counted (malformed()); `out` may then hold part of it, so it is
  // reset before the next try.
  bool Take(T* out) {
    eprosima::fastdds::dds::SampleInfo info;
    for (;;) {
      const uint64_t before = detail::deserialize_failures;
      const auto rc = reader_->take_next_sample(out, &info);
      if (detail::deserialize_failures != before) {
        malformed_ += detail::deserialize_failures - before;
        // Whatever `out` holds now may be part of a refused sample.
        if (rc == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
          *out = T();
          continue;
        }
      }
      if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) return false;
      if (info.valid_data) return true;
    }
  }
  // Samples dropped because they did not decode (bad CDR, over the payload cap).
  uint64_t malformed() const { return malformed_; }
  // Waits up to `seconds` for an unread sample; true when one is there.
  bool Wait(double seconds) {
    const int32_t s = int32_t(seconds);
    const uint32_t ns = uint32_t((seconds - s) * 1e9);
    return reader_->wait_for_unread_message(eprosima::fastrtps::Duration_t(s, ns));
  }
  int matched() const {
    eprosima::fastdds::dds::SubscriptionMatchedStatus s;
    reader_->get_subscription_matched_status(s);
    return s.current_count;
  }

 private:
  Participant& p_;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  uint64_t malformed_ = 0;
};

}  // namespace ddq::dds
