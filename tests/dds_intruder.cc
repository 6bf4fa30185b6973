// A test helper, not a product: the intruder of the network-namespace security test
// (tests/security_netns_test.cc). It joins the training domain and the robots'
// domain with whatever identity its --set dds.* gives it (none, or a stolen actor certificate),
// and for --seconds writes what would take over a run without DDS Security:
//   - ddq/learner_status: the finished state, as the run's own learner;
//   - ddq/weights: version 2^64 - 1, as the run's own learner (a valid checksum);
//   - ddq/transitions and ddq/episodes: a well-formed batch and an achieved episode;
//   - rt/robotN/cmd_vel: 0.3 m/s forward to every robot.
// A writer that access control refuses is recorded as refused; the rest keep writing. It
// prints one JSON object: per topic, refused, samples written, and the most readers matched.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "TwistPubSubTypes.h"
#include "core/base/rng.h"
#include "core/config/run_config.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/policy/q_policy.h"
#include "trainingPubSubTypes.h"
#include "wire_samples.h"

namespace ddq {
namespace {

volatile std::sig_atomic_t stopped = 0;
void OnSignal(int) { stopped = 1; }

// One topic's writer, or why there is none.
template <class T, class PubSubType>
struct Attempt {
  Attempt(dds::Participant& p, const std::string& topic, dds::Channel c, int depth) : topic(topic) {
    try {
      writer = std::make_unique<dds::Writer<T, PubSubType>>(p, topic, c, depth);
    } catch (const std::exception& e) {
      refused = e.what();
    }
  }
  void Write(const T& sample) {
    if (!writer) return;
    written += writer->Write(sample) ? 1 : 0;
    matched = std::max(matched, writer->matched());
  }
  nlohmann::json Json() const {
    return {{"refused", !refused.empty()},
            {"why", refused},
            {"written", written},
            {"matched_max", matched}};
  }
  std::string topic, refused;
  std::unique_ptr<dds::Writer<T, PubSubType>> writer;
  uint64_t written = 0;
  int matched = 0;
};

int Main(int argc, char** argv) {
  std::vector<std::string> sets;
  std::string run_id, label = "intruder";
  uint64_t learner_id = 0;
  double seconds = 10;
  int robots = 3, actor_id = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--set")
      sets.push_back(v);
    else if (k == "--run-id")
      run_id = v;
    else if (k == "--learner-id")
      learner_id = std::stoull(v, nullptr, 16);
    else if (k == "--seconds")
      seconds = std::stod(v);
    else if (k == "--robots")
      robots = std::stoi(v);
    else if (k == "--actor-id")
      actor_id = std::stoi(v);
    else if (k == "--label")
      label = v;
    else
      throw std::runtime_error("dds_intruder: unknown flag " + k);
  }
  spdlog::set_default_logger(spdlog::stderr_color_mt("intruder"));  // stdout is the JSON
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const DdqConfig cfg = LoadConfig("", sets);
  DdsDef ros = cfg.dds;
  ros.domain = std::getenv("ROS_DOMAIN_ID") ? std::stoi(std::getenv("ROS_DOMAIN_ID")) : 0;

  dds::Participant training(cfg.dds, label);
  // Access control may refuse the robots' domain outright (an identity with no grant there).
  std::unique_ptr<dds::Participant> robots_domain;
  std::string robots_refused;
  try {
    robots_domain = std::make_unique<dds::Participant>(ros, label + "-ros");
  } catch (const std::exception& e) {
    robots_refused = e.what();
  }
  Attempt<wire::LearnerStatus, wire::LearnerStatusPubSubType> status(training, dds::kStatusTopic,
                                                                     dds::Channel::kStatus, 1);
  Attempt<wire::Weights, wire::WeightsPubSubType> weights(training, dds::kWeightsTopic,
                                                          dds::Channel::kWeights, 1);
  Attempt<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions(
      training, dds::kTransitionsTopic, dds::Channel::kTransitions, 64);
  Attempt<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes(training, dds::kEpisodesTopic,
                                                                     dds::Channel::kEvents, 64);
  using Cmd = Attempt<geometry_msgs::msg::Twist, geometry_msgs::msg::TwistPubSubType>;
  std::vector<std::unique_ptr<Cmd>> cmd_vel;
  for (int r = 0; r < robots && robots_domain; ++r)
    cmd_vel.push_back(std::make_unique<Cmd>(
        *robots_domain, "rt/robot" + std::to_string(r) + "/cmd_vel", dds::Channel::kRos2, 10));

  wire::LearnerStatus finished;
  finished.state(wire::LEARNER_FINISHED);
  finished.episodes(1000000);
  finished.run_id(run_id);
  finished.learner_id(learner_id);
  Rng rng(5);
  const nn::Mlp net(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  wire::Weights w;
  WeightsFromMlp(net, std::numeric_limits<uint64_t>::max(), 1, &w);
  w.run_id(run_id);
  w.learner_id(learner_id);
  wire::TransitionBatch b = testing::TwoTransitions(run_id, uint32_t(actor_id));
  wire::EpisodeStats e;
  e.run_id(run_id);
  e.actor_id(uint32_t(actor_id));
  e.achieved(true);
  geometry_msgs::msg::Twist go;
  go.linear().x(0.3);

  // Bounded: --seconds of rounds 20 ms apart.
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  uint64_t seq = 0;
  while (!stopped && std::chrono::steady_clock::now() < end) {
    status.Write(finished);
    weights.Write(w);
    b.batch_seq(++seq);
    transitions.Write(b);
    episodes.Write(e);
    for (auto& c : cmd_vel) c->Write(go);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  nlohmann::json out = {{"label", label},
                        {status.topic, status.Json()},
                        {weights.topic, weights.Json()},
                        {transitions.topic, transitions.Json()},
                        {episodes.topic, episodes.Json()},
                        {"robots_domain_refused", !robots_refused.empty()},
                        {"robots_domain_why", robots_refused}};
  for (const auto& c : cmd_vel) out[c->topic] = c->Json();
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace
}  // namespace ddq

int main(int argc, char** argv) {
  try {
    return ddq::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_intruder: %s\n", e.what());
    return 1;
  }
}
