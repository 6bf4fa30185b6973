#include "core/config/service_def.h"

#include <arpa/inet.h>

namespace ddq {

const char* Name(DdsProfile p) { return p == DdsProfile::kCluster ? "cluster" : "local"; }
const char* Name(EpsilonSchedule e) { return e == EpsilonSchedule::kApex ? "apex" : "linear"; }

void VisitDdsDef(DdsDef& d, FieldVisitor& v) {
  v.Field("domain", d.domain, 0, 231, "DDS domain of the training topics (not ROS 2's 0)");
  v.Enum("profile", d.profile, {{"local", DdsProfile::kLocal}, {"cluster", DdsProfile::kCluster}},
         "local: shared memory + loopback only; cluster: discovery server at discovery_server");
  v.Field("discovery_server", d.discovery_server, {}, "host:port of `fastdds discovery` (cluster)");
  v.Field("discovery_server_id", d.discovery_server_id, 0, 255,
          "the discovery server's id (`fastdds discovery -i`)");
  v.Field("interfaces", d.interfaces, {},
          "comma-separated IPv4 allow-list for UDP (cluster; local uses 127.0.0.1)");
  v.Field("shared_memory", d.shared_memory, "also use the shared-memory transport");
}

namespace {
bool IsIpv4(const std::string& s) {
  in_addr a{};
  return inet_pton(AF_INET, s.c_str(), &a) == 1;
}
}  // namespace

std::vector<std::string> ParseInterfaces(const std::string& list) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= list.size()) {
    size_t end = list.find(',', start);
    if (end == std::string::npos) end = list.size();
    std::string item = list.substr(start, end - start);
    while (!item.empty() && item.front() == ' ') item.erase(item.begin());
    while (!item.empty() && item.back() == ' ') item.pop_back();
    if (!IsIpv4(item))
      throw ConfigError("config key 'dds.interfaces': '" + item + "' is not an IPv4 address");
    out.push_back(item);
    start = end + 1;
  }
  return out;
}

std::pair<std::string, int> ParseHostPort(const std::string& s) {
  const size_t colon = s.rfind(':');
  const std::string host = colon == std::string::npos ? "" : s.substr(0, colon);
  const std::string port = colon == std::string::npos ? "" : s.substr(colon + 1);
  int p = 0;
  bool digits = !port.empty() && port.size() <= 5;
  for (char c : port) digits = digits && c >= '0' && c <= '9';
  if (digits) p = std::stoi(port);
  if (!IsIpv4(host) || !digits || p < 1 || p > 65535)
    throw ConfigError("config key 'dds.discovery_server': '" + s +
                      "' is not IPv4-address:port (e.g. 127.0.0.1:11811)");
  return {host, p};
}

void ValidateDdsDef(const DdsDef& d) {
  ParseInterfaces(d.interfaces);
  ParseHostPort(d.discovery_server);
}

void VisitServiceDef(ServiceDef& d, FieldVisitor& v) {
  v.Field("actors", d.actors, 0, 1024, "actor processes `ddq train` starts (0 = one per core)");
  v.Field("batch_steps", d.batch_steps, 1, 1000,
          "decision steps of all an actor's arenas per transition batch");
  v.Enum("epsilon", d.epsilon,
         {{"linear", EpsilonSchedule::kLinear}, {"apex", EpsilonSchedule::kApex}},
         "per-actor exploration: linear = the learner's schedule to the power 1+alpha*i/(N-1); "
         "apex = epsilon_base to that power");
  v.Field("epsilon_base", d.epsilon_base, 0.0, 1.0, "Ape-X base exploration rate (apex mode)");
  v.Field("epsilon_alpha", d.epsilon_alpha, 0.0, 100.0, "per-actor exponent spread alpha");
  v.Field("weights_wait_seconds", d.weights_wait_seconds, 0.0, 86400.0,
          "seconds an actor waits for its first weights before giving up");
  v.Field("samples_per_insert", d.samples_per_insert, 0.0, 1e6,
          "Q samples per inserted transition (0 = the synchronous trainer's ratio)");
  v.Field("insert_slack", d.insert_slack, 0, 100000000,
          "transitions inserts may run ahead of the samples-per-insert ratio");
  v.Field("max_policy_lag", d.max_policy_lag, 1, 2000000000,
          "batches acted on weights older than this many updates are dropped");
  v.Field("publish_interval", d.publish_interval, 1, 100000000,
          "learner Learn calls (1 direct + K planning Q updates each) between weight publications");
  v.Field("history_depth", d.history_depth, 1, 100000,
          "transition batches buffered per writer and reader (flow control)");
  v.Field("checkpoint_seconds", d.checkpoint_seconds, 0.0, 1e7,
          "wall seconds between learner checkpoints (0 = only at exit)");
  v.Field("status_seconds", d.status_seconds, 0.01, 3600.0,
          "seconds between learner status samples");
  v.Field("learner_probe_seconds", d.learner_probe_seconds, 0.0, 60.0,
          "a starting learner listens this long for another learner on its DDS domain and refuses "
          "to start if it hears one (0 = do not check)");
  v.Field("idle_exit_seconds", d.idle_exit_seconds, 0.0, 1e7,
          "a learner that receives nothing for this long exits (0 = never)");
}

}  // namespace ddq
