// The distributed service's settings (DESIGN §2, §6): YAML sections `dds` (transport and
// discovery) and `service` (actors, learner flow control, launcher). Plain data in core/ so
// that every role reads the same config.
#pragma once

#include <string>
#include <vector>

#include "core/config/config.h"

namespace ddq {

enum class DdsProfile { kLocal, kCluster };
enum class EpsilonSchedule { kLinear, kApex };
const char* Name(DdsProfile p);
const char* Name(EpsilonSchedule e);

struct DdsDef {
  // Training traffic stays off the robots' ROS 2 domain (0) by default.
  int domain = 42;
  // "local": shared memory + UDP on 127.0.0.1 only, peers found on loopback, nothing leaves
  // the machine. "cluster": discovery through a Fast DDS discovery server (`fastdds
  // discovery`) at `discovery_server`, UDP on `interfaces`.
  DdsProfile profile = DdsProfile::kLocal;
  std::string discovery_server = "127.0.0.1:11811";  // host:port of the discovery server
  int discovery_server_id = 0;                       // the server's `fastdds discovery -i`
  // Interface allow-list (comma-separated IPv4 addresses) for UDP in "cluster" (127.0.0.1 is
  // always added); "local" uses 127.0.0.1 only, whatever this says.
  std::string interfaces = "127.0.0.1";
  bool shared_memory = true;  // add the shared-memory transport (same-host peers)
};
void VisitDdsDef(DdsDef& def, FieldVisitor& v);
void ValidateDdsDef(const DdsDef& def);
// "a.b.c.d,e.f.g.h" -> {"a.b.c.d", "e.f.g.h"}; throws ConfigError naming dds.interfaces.
std::vector<std::string> ParseInterfaces(const std::string& list);
// "host:port" -> (host, port); throws ConfigError naming dds.discovery_server.
std::pair<std::string, int> ParseHostPort(const std::string& s);

struct ServiceDef {
  // --- actors ---
  int actors = 0;       // actors `ddq train` starts (0 = one per core)
  int batch_steps = 4;  // decision steps of all arenas per transition batch
  // kLinear: the learner's schedule, sharpened per actor as eps^(1 + alpha*i/(N-1));
  // kApex: base^(1 + alpha*i/(N-1)).
  EpsilonSchedule epsilon = EpsilonSchedule::kLinear;
  double epsilon_base = 0.4;           // Ape-X's base rate (apex mode)
  double epsilon_alpha = 1.0;          // spread exponent alpha (Ape-X used 7 with 360 actors)
  double weights_wait_seconds = 10.0;  // an actor waits this long for its first weights
  // --- learner ---
  double samples_per_insert = 0;   // Q samples per inserted transition (0 = the synchronous
                                   // trainer's: updates_per_step * batch / (3 * run.arenas))
  int insert_slack = 1024;         // transitions inserts may run ahead of that ratio
  int max_policy_lag = 2000;       // batches acted on weights older than this (updates) are dropped
  int publish_interval = 25;       // Learn calls (1 direct + K planning Q updates each) between
                                   // weight publications
  int history_depth = 8;           // transition batches buffered per writer/reader (flow control)
  double checkpoint_seconds = 60;  // wall seconds between learner checkpoints (0 = only at exit)
  double status_seconds = 0.25;    // seconds between learner status samples
  double learner_probe_seconds = 1.0;  // a starting learner listens this long for another
                                       // learner's status on its domain, and refuses to start
                                       // if it hears one (0 = do not check)
  double idle_exit_seconds = 0;        // a learner with no data for this long exits (0 = never)
};
void VisitServiceDef(ServiceDef& def, FieldVisitor& v);

}  // namespace ddq
