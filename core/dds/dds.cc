#include "core/dds/dds.h"

#include <arpa/inet.h>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/config.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <netinet/in.h>
#include <spdlog/fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <filesystem>
#include <mutex>
#include <random>

#include "core/security/pki.h"

namespace ddq::dds {

namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps::rtps;
using eprosima::fastdds::rtps::SharedMemTransportDescriptor;
using eprosima::fastdds::rtps::UDPv4TransportDescriptor;

namespace {

// Says in the log what the host names of a dds.* key resolved to: the training domain's DDS
// uses IPv4 alone, so a name is its first IPv4 address (ResolveIpv4).
template <class Resolved>
void LogResolved(const char* key, const std::string& given, const Resolved& addresses) {
  if (std::none_of(given.begin(), given.end(), [](char c) { return std::isalpha(uint8_t(c)); }))
    return;
  spdlog::info("dds: {} '{}' is {} (IPv4; DDS here uses IPv4 only)", key, given,
               fmt::join(addresses, ", "));
}

// Participants on one host find each other through up to this many loopback ports.
constexpr uint32_t kLoopbackPeers = 64;

// Fast DDS 2.9 cannot combine its discovery server with the security plugins (2.10 can).
constexpr bool kDiscoveryServerWithSecurity = FASTRTPS_VERSION_MAJOR > 2 ||
                                              (FASTRTPS_VERSION_MAJOR == 2 &&
                                               FASTRTPS_VERSION_MINOR >= 10);

// Fast DDS's built-in security plugins on the files of `ddq pki init` (core/security/pki.h).
// Every file is checked here, so that a missing one is named, not a bare refusal later.
void AddSecurity(const DdsDef& def, fdds::DomainParticipantQos* q) {
  const std::string dir = std::filesystem::absolute(def.security_dir).string();
  // The files, by what they are: this project's layout (`ddq pki init`: one folder, a file
  // stem per role) or an SROS2 enclave's (`ddq pki init --ros2`, ros2 security).
  std::string who;
  pki::ParticipantFiles files;
  if (def.security_enclave) {
    files = pki::EnclaveFiles();
    who = "the SROS2 enclave " + dir;
  } else {
    if (def.security_role.empty())
      throw std::runtime_error("dds.security_dir is set but dds.security_role is not");
    files = pki::RoleFiles(def.security_role, def.protection == DdsProtection::kSign
                                                  ? pki::Protection::kSign
                                                  : pki::Protection::kEncrypt);
    who = std::string(Name(def.protection)) + ", as " + def.security_role + ", from " + dir;
  }
  for (const std::string& f : files.All())
    if (!std::filesystem::is_regular_file(dir + "/" + f))
      throw std::runtime_error(
          "DDS Security: " + dir + "/" + f + " is missing (" +
          (def.security_enclave ? "the SROS2 enclave; `ddq pki init --ros2` makes a keystore"
                                : "dds.security_dir " + def.security_dir + ", dds.security_role " +
                                      def.security_role + "; `ddq pki init` makes the files") +
          ")");
  spdlog::info("dds: domain {} with DDS Security ({})", def.domain, who);
  const std::string file = "file://" + dir + "/";
  auto& p = q->properties().properties();
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file + files.identity_ca);
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file + files.cert);
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file + files.key);
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca",
                 file + files.permissions_ca);
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", file + files.governance);
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", file + files.permissions);
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

// The cluster profile's discovery: a client of the discovery server at dds.discovery_server.
void AddDiscoveryServer(const DdsDef& def, eprosima::fastrtps::rtps::BuiltinAttributes* b) {
  const auto [host, port] = ParseHostPort(def.discovery_server);
  LogResolved("dds.discovery_server", def.discovery_server, std::vector<std::string>{host});
  eprosima::fastdds::rtps::RemoteServerAttributes server;
  if (!eprosima::fastdds::rtps::get_server_client_default_guidPrefix(def.discovery_server_id,
                                                                     server.guidPrefix))
    throw std::runtime_error("dds.discovery_server_id " + std::to_string(def.discovery_server_id) +
                             " has no default GUID prefix");
  frtps::Locator_t loc;
  frtps::IPLocator::setIPv4(loc, host);
  loc.port = uint32_t(port);
  server.metatrafficUnicastLocatorList.push_back(loc);
  b->discovery_config.discoveryProtocol = frtps::DiscoveryProtocol_t::CLIENT;
  b->discovery_config.m_DiscoveryServers.push_back(server);
}

fdds::DomainParticipantQos MakeParticipantQos(const DdsDef& def, const std::string& name,
                                              int participant_id) {
  fdds::DomainParticipantQos q;
  q.name(name);
  q.wire_protocol().participant_id = participant_id;
  auto& t = q.transport();
  t.use_builtin_transports = false;
  if (def.shared_memory) {
    auto shm = std::make_shared<SharedMemTransportDescriptor>();
    // A port left by a killed process is declared dead after this long (default 1 s), which is
    // what a restarted peer waits for before it can talk to the survivors.
    shm->healthy_check_timeout_ms(200);
    // Room for the transition batches in flight (dds.shm_segment_kb): with Fast DDS's 512 KB
    // the channel stalled on repairs at a third of its rate.
    shm->segment_size(uint32_t(def.shm_segment_kb) * 1024u);
    t.user_transports.push_back(shm);
  }
  auto udp = std::make_shared<UDPv4TransportDescriptor>();
  udp->maxInitialPeersRange = kLoopbackPeers;
  auto& b = q.wire_protocol().builtin;
  // A dead peer is noticed within seconds, not the default 20 s, so its unacknowledged
  // transitions stop holding up the writers.
  b.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(4, 0);
  // Announcing every 250 ms lets a restarted peer be found well within a second.
  b.discovery_config.leaseDuration_announcementperiod =
      eprosima::fastrtps::Duration_t(0, 250000000);
  if (def.profile == DdsProfile::kLocal) {
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    frtps::Locator_t peer;
    frtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
    b.initialPeersList.push_back(peer);
  } else {
    // Loopback always stays in the list: Fast DDS 2.9 rewrites the addresses of same-host
    // peers (e.g. a discovery server next to the learner) to 127.0.0.1, and would drop them
    // if loopback were filtered out.
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    const std::vector<std::string> interfaces = ParseInterfaces(def.interfaces);
    LogResolved("dds.interfaces", def.interfaces, interfaces);
    for (const std::string& ip : interfaces)
      if (ip != "127.0.0.1") udp->interfaceWhiteList.push_back(ip);
    const std::vector<std::string> peers = ParseInitialPeers(def.initial_peers);
    LogResolved("dds.initial_peers", def.initial_peers, peers);
    if (!peers.empty()) {
      // SIMPLE discovery by unicast only: announcements go to the well-known ports of the first
      // kLoopbackPeers participants on each peer and on this host (127.0.0.1, for the
      // processes next to this one), and a metatraffic locator of our own (any allowed
      // address, the well-known port) means Fast DDS opens no multicast locator.
      std::vector<std::string> hosts = {"127.0.0.1"};
      for (const std::string& ip : peers)
        if (ip != "127.0.0.1") hosts.push_back(ip);
      for (const std::string& ip : hosts) {
        frtps::Locator_t peer;
        frtps::IPLocator::setIPv4(peer, ip);
        b.initialPeersList.push_back(peer);
      }
      frtps::Locator_t any;
      any.kind = LOCATOR_KIND_UDPv4;
      any.port = 0;
      b.metatrafficUnicastLocatorList.push_back(any);
    } else {
      if (!def.security_dir.empty() && !kDiscoveryServerWithSecurity)
        throw std::runtime_error(
            "dds.security_dir with dds.profile=cluster needs dds.initial_peers: Fast DDS " +
            std::string(FASTRTPS_VERSION_STR) +
            " cannot run a discovery server together with DDS Security (that needs 2.10 or "
            "later); list the other hosts' addresses in dds.initial_peers (docs/SECURITY.md)");
      AddDiscoveryServer(def, &b);
    }
  }
  t.user_transports.push_back(udp);
  if (!def.security_dir.empty()) AddSecurity(def, &q);
  return q;
}

// Fast DDS's log entries as spdlog lines: "Fast DDS SECURITY: <message> (<function>)".
class SpdlogConsumer : public fdds::LogConsumer {
 public:
  void Consume(const fdds::Log::Entry& e) override {
    const auto level = e.kind == fdds::Log::Kind::Error     ? spdlog::level::err
                       : e.kind == fdds::Log::Kind::Warning ? spdlog::level::warn
                                                            : spdlog::level::info;
    spdlog::log(level, "Fast DDS {}: {} ({})", e.context.category ? e.context.category : "",
                e.message, e.context.function ? e.context.function : "");
  }
};

// RTPS well-known ports (PB 7400, DG 250, PG 2, d1 10, d3 11) of participant `id`.
bool PortFree(int port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return true;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  const bool ok = bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  close(fd);
  return ok;
}

bool PortsFree(int domain, int id) {
  const int base = 7400 + 250 * domain;
  return PortFree(base + 10 + 2 * id) && PortFree(base + 11 + 2 * id);
}

}  // namespace

namespace {

// The channel's shape, on a writer's or a reader's QoS alike.
template <class Qos>
void ApplyChannel(Qos& q, Channel c, int depth) {
  depth = std::max(1, depth);
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  switch (c) {
    case Channel::kTransitions:
      q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
      q.resource_limits().max_samples = depth;
      q.resource_limits().max_instances = 1;
      q.resource_limits().max_samples_per_instance = depth;
      break;
    case Channel::kWeights:
      q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      break;
    case Channel::kEvents:
      break;
    case Channel::kStatus:  // the newest is what counts (a reader may keep more: `depth`)
      break;
    case Channel::kRos2:
      q.history().depth = 10;
      break;
    case Channel::kRos2Latched:
      q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().depth = 1;
      break;
  }
  // No data sharing: Fast DDS would put the bounded types (episodes, status) in per-endpoint
  // /dev/shm segments that a killed process never removes. The shared-memory transport still
  // carries them between processes on one host.
  q.data_sharing().off();
  // Large samples are not copied into a fixed pool sized from the type's bound.
  q.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
}

}  // namespace

uint32_t MaxPayloadBytes(Channel c) {
  switch (c) {
    case Channel::kTransitions:
    case Channel::kWeights:
      return 64u << 20;
    default:
      return 4u << 20;
  }
}

void CheckSecurityChoice(const DdsDef& def, const std::string& who) {
  if (!def.security_dir.empty()) return;
  const std::string reach = def.profile == DdsProfile::kLocal
                                ? "any process on this host"
                                : "any host that reaches dds.interfaces (" + def.interfaces + ")";
  if (!def.allow_insecure)
    throw ConfigError(
        who + ": DDS Security is off (no dds.security_dir), and " + reach + " could read domain " +
        std::to_string(def.domain) +
        " and write samples that pass every check. Make the files with `ddq pki init DIR "
        "--training-domain " +
        std::to_string(def.domain) +
        "` and set dds.security_dir=DIR and dds.security_role=<role>, or set "
        "dds.allow_insecure=true to run without (docs/SECURITY.md)");
  spdlog::warn(
      "{}: DDS Security is off (dds.allow_insecure): {} can read domain {} and impersonate this "
      "run's learner and actors (docs/SECURITY.md)",
      who, reach, def.domain);
}

DdsDef RobotsDomainDds(const DdsDef& training, int ros_domain, const std::string& enclave,
                       const std::string& who, bool own_pki) {
  DdsDef ros = training;
  ros.domain = ros_domain;
  if (!own_pki) ros.security_dir.clear(), ros.security_role.clear();
  const auto env = [](const char* name) {
    const char* v = std::getenv(name);
    return std::string(v ? v : "");
  };
  if (env("ROS_SECURITY_ENABLE") != "true") {
    WarnIfRobotsDomainOpen(ros, who);
    return ros;
  }
  const bool enforce = env("ROS_SECURITY_STRATEGY") == "Enforce";
  const std::string keystore = env("ROS_SECURITY_KEYSTORE");
  const std::string name =
      env("ROS_SECURITY_ENCLAVE_OVERRIDE").empty() ? enclave : env("ROS_SECURITY_ENCLAVE_OVERRIDE");
  std::string missing;
  if (keystore.empty()) {
    missing = "ROS_SECURITY_KEYSTORE is not set";
  } else {
    const std::string dir = keystore + "/enclaves" + (name.front() == '/' ? "" : "/") + name;
    for (const std::string& f : pki::EnclaveFiles().All())
      if (missing.empty() && !std::filesystem::is_regular_file(dir + "/" + f))
        missing = dir + "/" + f + " is missing";
    ros.security_dir = dir;
  }
  if (missing.empty()) {
    ros.security_enclave = true;
    return ros;
  }
  // ROS 2's rule: Enforce refuses to start; otherwise (Permissive) it runs without security.
  if (enforce)
    throw ConfigError(who + ": ROS_SECURITY_ENABLE=true and ROS_SECURITY_STRATEGY=Enforce, but " +
                      missing + " (the enclave " + name +
                      "; `ddq pki init --ros2 DIR` makes a keystore)");
  spdlog::warn(
      "{}: ROS_SECURITY_ENABLE=true, but {}: running without DDS Security "
      "(ROS_SECURITY_STRATEGY is not Enforce)",
      who, missing);
  ros.security_dir.clear();
  ros.security_role.clear();
  WarnIfRobotsDomainOpen(ros, who);
  return ros;
}

void WarnIfRobotsDomainOpen(const DdsDef& ros, const std::string& who) {
  if (!ros.security_dir.empty()) return;
  spdlog::warn(
      "{}: the robots' ROS 2 domain {} runs without DDS Security: {} can command the robots "
      "(rt/robot<k>/cmd_vel, past the bridge's limits), fake their poses, enable or disable "
      "them, and press or release the e-stop (docs/SECURITY.md)",
      who, ros.domain,
      ros.profile == DdsProfile::kLocal
          ? "any process on this host"
          : "any host on the robots' network (" + ros.interfaces + ")");
}

fdds::DataWriterQos WriterQos(Channel c, int depth, double nack_ms) {
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  // Weights: one sample kept for late joiners, whatever the reader keeps.
  ApplyChannel(q, c, c == Channel::kWeights ? 1 : depth);
  // write() waits this long for room before it gives up (the actor then retries or counts).
  if (c == Channel::kTransitions) {
    q.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 200000000);
    // The learner's back-pressure is its full reader: it refuses new batches until it has taken
    // some, and the writer resends what was refused when the reader's ACKNACK asks for it, after
    // this delay. Fast DDS's 5 ms default lets a learner that keeps up take over 1 M
    // transitions/s; the 20 ms this had before stalled the channel at 0.3 M/s, with writes
    // blocked for up to 200 ms. The cost is CPU in a throttled actor's resends
    // (docs/SCALING.md, "Ingest").
    q.reliable_writer_qos().times.nackResponseDelay = eprosima::fastrtps::Duration_t(nack_ms / 1e3);
  }
  // The robots' topics: a heartbeat every 100 ms instead of Fast DDS's 3 s, so the readers
  // acknowledge within a tenth of a second. The bridge's zeros on exit wait for exactly that.
  if (c == Channel::kRos2 || c == Channel::kRos2Latched)
    q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
  return q;
}

fdds::DataReaderQos ReaderQos(Channel c, int depth) {
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  ApplyChannel(q, c, depth);
  return q;
}

Participant::Participant(const DdsDef& def, const std::string& name)
    : transitions_nack_ms_(def.transitions_nack_ms) {
  // Roles that share a process (tests, benches) talk through the same transports as separate
  // processes do; Fast DDS's intra-process shortcut also does not honour the transitions'
  // KEEP_ALL flow control the same way.
  static const bool intraprocess_off = [] {
    eprosima::fastrtps::LibrarySettingsAttributes lib;
    lib.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(lib);
    // Fast DDS's own log goes to stdout by default, where it would break `--json` output:
    // it goes to spdlog (stderr) instead.
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<SpdlogConsumer>());
    return true;
  }();
  (void)intraprocess_off;
  // One participant created at a time per process: two threads creating participants at once
  // (the ingest and broadcast benches' synthetic actors do) deadlocked inside Fast DDS 2.9's
  // DomainParticipantImpl::enable() about once in 25 bench runs, stuck on a mutex for good.
  static std::mutex creation;
  const std::lock_guard<std::mutex> lock(creation);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  // A participant id (hence its ports) drawn at random rather than the lowest free one: a
  // process restarted after kill -9 would otherwise take over the dead one's shared-memory
  // port, and the survivors need over a second to notice that the port changed hands.
  // Fast DDS binds its unicast ports shared (SO_REUSEADDR), so two processes could end up on
  // one id; an id is only taken when both of its ports can be bound exclusively right now.
  std::random_device rd;
  for (int attempt = 0; attempt < 64 && !participant_; ++attempt) {
    const int id = int(rd() % kLoopbackPeers);
    if (attempt < 60 && !PortsFree(def.domain, id)) continue;
    participant_ = factory->create_participant(def.domain, MakeParticipantQos(def, name, id));
  }
  if (!participant_)
    throw std::runtime_error("Fast DDS refused the participant '" + name + "' on domain " +
                             std::to_string(def.domain) + " (profile " +
                             std::string(Name(def.profile)) + ")");
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw std::runtime_error("cannot create a DDS publisher/subscriber for '" + name + "'");
  }
}

Participant::~Participant() {
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::FindOrCreateTopic(const std::string& name, fdds::TypeSupport type) {
  if (!participant_->find_type(type.get_type_name())) type.register_type(participant_);
  if (auto* d = participant_->lookup_topicdescription(name)) return static_cast<fdds::Topic*>(d);
  fdds::Topic* t = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw std::runtime_error("cannot create the DDS topic " + name);
  return t;
}

}  // namespace ddq::dds
