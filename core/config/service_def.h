// The distributed service's settings (docs/ARCHITECTURE.md, docs/SERVICE.md): YAML sections `dds`
// (transport and discovery) and `service` (actors, learner flow control, launcher). Plain data in
// core/ so that every role reads the same config.
#pragma once

#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/config/host_address.h"

namespace ddq {

enum class DdsProfile { kLocal, kCluster };
enum class EpsilonSchedule { kLinear, kApex };
// What DDS Security does to the bytes on the wire (core/security/pki.h, Protection).
enum class DdsProtection { kSign, kEncrypt };
const char* Name(DdsProfile p);
const char* Name(DdsProtection p);
const char* Name(EpsilonSchedule e);

struct DdsDef {
  int domain = 42;
  DdsProfile profile = DdsProfile::kLocal;
  std::string discovery_server = "127.0.0.1:11811";
  int discovery_server_id = 0;
  std::string interfaces = "127.0.0.1";
  std::string initial_peers;
  bool shared_memory = true;
  int shm_segment_kb = 4096;
  std::string security_dir;
  std::string security_role;
  DdsProtection protection = DdsProtection::kEncrypt;
  bool allow_insecure = false;
  // Not a config key: security_dir is an SROS2 enclave's directory (cert.pem, key.pem, ...), set
  // from ROS 2's own switches on the robots' domain (dds::RobotsDomainDds).
  bool security_enclave = false;
  double transitions_nack_ms = 5.0;
};

// The fields' units, ranges and meanings, written once: YAML keys, --set, range checks, the
// resolved-config dump and `ddq config --doc` all come from here.
inline void VisitDdsDef(DdsDef& d, FieldVisitor& v) {
  // Training traffic stays off the robots' ROS 2 domain (0) by default.
  v.Field("domain", d.domain, 0, 231, "DDS domain of the training topics (not ROS 2's 0)");
  // "local": shared memory + UDP on 127.0.0.1 only, peers found on loopback, nothing leaves
  // the machine. "cluster": discovery through a Fast DDS discovery server (`fastdds
  // discovery`) at `discovery_server`, UDP on `interfaces`.
  v.Enum("profile", d.profile, {{"local", DdsProfile::kLocal}, {"cluster", DdsProfile::kCluster}},
         "local: shared memory + loopback only; cluster: discovery server at discovery_server");
  v.Field("discovery_server", d.discovery_server, {},
          "host:port of `fastdds discovery` (cluster); the host an IPv4 address or a name");
  v.Field("discovery_server_id", d.discovery_server_id, 0, 255,
          "the discovery server's id (`fastdds discovery -i`)");
  // Interface allow-list (comma-separated IPv4 addresses or host names) for UDP in "cluster"
  // (127.0.0.1 is always added); "local" uses 127.0.0.1 only, whatever this says.
  v.Field("interfaces", d.interfaces, {},
          "comma-separated allow-list for UDP, IPv4 addresses or host names (cluster; local uses "
          "127.0.0.1)");
  // "cluster" with initial peers: SIMPLE discovery by unicast to these hosts, and no multicast
  // at all. The secure cluster profile needs it: Fast DDS 2.9 cannot run its discovery server
  // together with DDS Security (2.10 can).
  v.Field("initial_peers", d.initial_peers, {},
          "cluster: comma-separated IPv4 addresses or host names of the other hosts, discovered by "
          "unicast "
          "instead of through discovery_server (\"\" = use the discovery server)");
  v.Field("shared_memory", d.shared_memory, "also use the shared-memory transport");
  // Each participant's shared-memory segment holds the samples its writers have sent until every
  // reader has let go of them: for an actor, its writer's and the learner's reader's windows of
  // transition batches (2 x service.history_depth x about 27 KB at the defaults). Fast DDS's
  // 512 KB default was nearly full at that, a full segment turns a write into a repair, and the
  // channel stalled at 0.3 M transitions/s; at 4 MB it carries 0.85-0.97 M/s at an actor's
  // 96-transition batch (docs/SCALING.md, "Ingest"). The segment is a sparse file in /dev/shm,
  // filled as it is used.
  v.Field("shm_segment_kb", d.shm_segment_kb, 64, 1048576,
          "KiB of each participant's shared-memory segment (Fast DDS's default: 512); it must hold "
          "the transition batches in flight, 2 x service.history_depth of them");
  // How long an actor's writer waits before resending transition batches the learner's reader
  // asked for again. Shorter lets a fast learner take more (docs/SCALING.md: at 20 ms the
  // channel stalled at 0.3 M transitions/s, at 5 ms it passes 1 M/s); longer costs a throttled
  // actor less CPU in resends (about 30 us an environment step at 20 ms, 45 at 5, 53 at 1).
  v.Field("transitions_nack_ms", d.transitions_nack_ms, 0.0, 1000.0,
          "milliseconds an actor's writer waits before resending transition batches a reader "
          "asked for (shorter: more ingest; longer: less resend CPU when the learner is behind)");
  // DDS Security (docs/SECURITY.md): the files of `ddq pki init`, and this process's identity.
  v.Field("security_dir", d.security_dir, {},
          "DDS Security: the directory `ddq pki init` wrote (\"\" = no security)");
  v.Field("security_role", d.security_role, {},
          "DDS Security: this process's identity in security_dir (learner, actor, launcher, "
          "bridge, twin)");
  // docs/SECURITY.md, "Costs": what each costs in ingest and broadcast, measured.
  v.Enum("protection", d.protection,
         {{"sign", DdsProtection::kSign}, {"encrypt", DdsProtection::kEncrypt}},
         "DDS Security: sign (every message authenticated, readable by a listener) or encrypt "
         "(authenticated and encrypted); every participant of a domain must agree");
  // Secure by default: ddq learner, actor, bridge and twin refuse to start without
  // security_dir unless this says so; `ddq train` makes a PKI of its own for the run.
  v.Field("allow_insecure", d.allow_insecure,
          "run without DDS Security: any process that can reach the domain can read the run and "
          "write samples that pass every check (a warning on every start)");
}
void ValidateDdsDef(const DdsDef& def);
// "a.b.c.d, node02" -> {"a.b.c.d", node02's address}: IPv4 addresses or host names, resolved
// here; throws ConfigError naming dds.interfaces.
std::vector<std::string> ParseInterfaces(const std::string& list,
                                         const HostResolver& resolve = SystemResolve);
// The same for dds.initial_peers ("" -> none).
std::vector<std::string> ParseInitialPeers(const std::string& list,
                                           const HostResolver& resolve = SystemResolve);
// "host:port" -> (IPv4 address, port), the host resolved; throws ConfigError naming
// dds.discovery_server.
std::pair<std::string, int> ParseHostPort(const std::string& s,
                                          const HostResolver& resolve = SystemResolve);

struct ServiceDef {
  // --- actors ---
  int actors = 0;
  int batch_steps = 4;
  EpsilonSchedule epsilon = EpsilonSchedule::kLinear;
  double epsilon_base = 0.4;
  double epsilon_alpha = 1.0;
  double weights_wait_seconds = 10.0;
  // --- learner ---
  double samples_per_insert = 0;
  int insert_slack = 1024;
  int max_policy_lag = 2000;
  int publish_interval = 25;
  int history_depth = 8;
  double checkpoint_seconds = 60;
  double status_seconds = 0.25;
  double learner_probe_seconds = 1.0;
  double idle_exit_seconds = 0;
  // --- whom to listen to (core/dds/pinning.h) ---
  std::string run_id;
  std::string learner_id;
  int group_member = 0;
  double learner_failover_seconds = 10;
  double max_clock_ahead_seconds = 600;
  // --- launcher ---
  double stall_seconds = 300;
  // ddq train restarts a child that dies (docs/SERVICE.md, "Supervision"): after
  // restart_backoff_seconds, doubled for each earlier death in the window (at most 30 s); more
  // than restart_limit deaths of one child within restart_window_seconds end the run.
  int restart_limit = 5;
  double learner_liveness_seconds = 60;
  // An actor whose batches a learner that seems matched takes none of for this long exits
  // (actors/actor.h), for its supervisor to start it as a new participant.
  double actor_liveness_seconds = 60;
  double restart_window_seconds = 300;
  double restart_backoff_seconds = 1;
  // --- metrics (docs/OPERATIONS.md) ---
  std::string metrics_host = "127.0.0.1";
  int metrics_port = 0;
  int actor_metrics_port = 0;
  int actor_metrics_port_stride = 1;
};

// The fields' units, ranges and meanings, written once: YAML keys, --set, range checks, the
// resolved-config dump and `ddq config --doc` all come from here.
inline void VisitServiceDef(ServiceDef& d, FieldVisitor& v) {
  v.Field("actors", d.actors, 0, 1024, "actor processes `ddq train` starts (0 = one per core)");
  v.Field("batch_steps", d.batch_steps, 1, 1000,
          "decision steps of all an actor's arenas per transition batch");
  v.Enum("epsilon", d.epsilon,
         {{"linear", EpsilonSchedule::kLinear}, {"apex", EpsilonSchedule::kApex}},
         "per-actor exploration: linear = the learner's schedule to the power 1+alpha*i/(N-1); "
         "apex = epsilon_base to that power");
  v.Field("epsilon_base", d.epsilon_base, 0.0, 1.0, "Ape-X base exploration rate (apex mode)");
  v.Field("epsilon_alpha", d.epsilon_alpha, 0.0, 100.0,
          "per-actor exponent spread alpha (Ape-X used 7 with 360 actors)");
  v.Field("weights_wait_seconds", d.weights_wait_seconds, 0.0, 86400.0,
          "seconds an actor waits for its first weights before giving up");
  v.Field("samples_per_insert", d.samples_per_insert, 0.0, 1e6,
          "Q samples per inserted transition (0 = the synchronous trainer's: updates_per_step * "
          "batch_size / (3 * run.arenas))");
  v.Field("insert_slack", d.insert_slack, 0, 100000000,
          "transitions inserts may run ahead of the samples-per-insert ratio");
  v.Field("max_policy_lag", d.max_policy_lag, 1, 2000000000,
          "batches acted on weights older than this many updates are dropped");
  v.Field("publish_interval", d.publish_interval, 1, 100000000,
          "learner Learn calls (1 direct + K planning Q updates each) between weight publications");
  v.Field("history_depth", d.history_depth, 1, 100000,
          "transition batches buffered per writer and reader (flow control)");
  v.Field("checkpoint_seconds", d.checkpoint_seconds, 0.0, 1e7,
          "wall seconds between learner checkpoints, and one at a learner's first eval point "
          "(0 = only at exit)");
  v.Field("status_seconds", d.status_seconds, 0.01, 3600.0,
          "seconds between learner status samples");
  v.Field("learner_probe_seconds", d.learner_probe_seconds, 0.0, 60.0,
          "a starting learner listens this long for another learner on its DDS domain and refuses "
          "to start if it hears one (0 = do not check)");
  v.Field("idle_exit_seconds", d.idle_exit_seconds, 0.0, 1e7,
          "a learner that receives nothing for this long exits (0 = never)");
  v.Field("run_id", d.run_id, {},
          "the run: a fresh learner takes it (\"\" = a new id), actors follow only its learner "
          "(\"\" = the first learner heard); letters, digits, . _ - (at most 64)");
  v.Field("group_member", d.group_member, 0, 1023,
          "the learner group member an actor sends its transitions to (0: member 0, or the one "
          "learner); ddq train sets it, actor i feeding member i mod --learners");
  v.Field("learner_id", d.learner_id, {},
          "actors follow only this learner of the run (16 hex digits, as in <out>/run.json; "
          "\"\" = the first heard, then another after learner_failover_seconds of silence); a "
          "learner given it takes it as its own (\"\" = a random one)");
  v.Field("learner_failover_seconds", d.learner_failover_seconds, 0.0, 86400.0,
          "an actor follows another learner of its run only after its own has been silent this "
          "long (a restart)");
  v.Field("max_clock_ahead_seconds", d.max_clock_ahead_seconds, 0.0, 1e7,
          "weights whose version is stamped further than this ahead of this host's clock are "
          "refused");
  v.Field("stall_seconds", d.stall_seconds, 0.0, 1e7,
          "ddq train stops a run with an error when no episode, insert or update happens for this "
          "long, or no status arrives (0 = never)");
  v.Field("restart_limit", d.restart_limit, 0, 1000000,
          "ddq train restarts a learner, actor or model server that dies; more than this many "
          "deaths of one child within restart_window_seconds end the run (0 = never restart)");
  v.Field("learner_liveness_seconds", d.learner_liveness_seconds, 0.0, 1e7,
          "ddq train kills and restarts a running learner, with actors running, that has made no "
          "progress it heard of for this long (a pause past the DDS lease, a hang), after "
          "joining DDS again at half of it (0 = never)");
  v.Field("actor_liveness_seconds", d.actor_liveness_seconds, 0.0, 1e7,
          "an actor exits with an error when a learner it appears matched with takes none of its "
          "batches for this long (after a pause past the DDS lease, Fast DDS may not match the "
          "two again), for its supervisor to start it afresh (0 = never)");
  v.Field("restart_window_seconds", d.restart_window_seconds, 1.0, 1e7,
          "the window in which restart_limit counts one child's deaths");
  v.Field("restart_backoff_seconds", d.restart_backoff_seconds, 0.0, 3600.0,
          "the wait before a restart, doubled for each earlier death in the window (at most "
          "30 s)");
  v.Field("metrics_host", d.metrics_host, {},
          "where the learner and the actors serve Prometheus metrics: an address or host name of "
          "this host (\"\" = no metrics); each lists its address in the run's endpoints.json");
  v.Field("metrics_port", d.metrics_port, 0, 65535, "the learner's metrics port (0 = any free)");
  v.Field("actor_metrics_port", d.actor_metrics_port, 0, 65535,
          "actor i serves metrics on this port + i * actor_metrics_port_stride (0 = any free "
          "port)");
  v.Field("actor_metrics_port_stride", d.actor_metrics_port_stride, 0, 1000,
          "ports between actor i's and actor i+1's (1 on a host with many actors; 0 where each "
          "actor has an address of its own, e.g. a Kubernetes pod)");
}
void ValidateServiceDef(const ServiceDef& def);
// service.learner_id as a number (0 when it is "").
uint64_t LearnerIdOf(const ServiceDef& def);

}  // namespace ddq
