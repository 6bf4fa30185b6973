// The files DDS Security's built-in plugins need: a CA, one identity per role, and
// the governance and permissions documents, signed by the CA as S/MIME (what Fast DDS's
// Access-Permissions plugin reads). `ddq pki init DIR` writes them. Keys are EC P-256 and are
// written with mode 0600. Everything is made with libcrypto; nothing calls a shell.
//
// What each role may do is written once, in Roles(): actors publish only transitions and
// episodes, the learner only weights and status, and on the robots' domain only the bridge
// publishes cmd_vel. Every other topic is denied by default.
#pragma once

#include <string>
#include <vector>

namespace ddq::pki {

struct TopicRule {
  int domain;                          // a DDS domain id
  std::vector<std::string> publish;    // topic names as on the wire ("ddq/weights",
  std::vector<std::string> subscribe;  // "rt/robot*/cmd_vel": fnmatch patterns)
};

struct Role {
  std::string name;     // file stem: <name>.cert.pem, <name>.key.pem
  std::string subject;  // the certificate's subject, RFC 2253 ("CN=ddq-learner,O=ddq")
  std::vector<TopicRule> rules;
};

struct PkiOptions {
  int training_domain = 42;  // dds.domain
  int robots_domain = 0;     // ROS_DOMAIN_ID
  int days = 365;            // validity of every certificate and grant
  // Subject alternative names of the model server's certificate (its TLS identity).
  std::vector<std::string> server_names = {"DNS:localhost", "IP:127.0.0.1"};
};

// learner, actor, launcher, bridge, twin (the robots, their camera and the operator's
// e-stop, simulated), model-server (TLS only: no DDS topic at all).
std::vector<Role> Roles(const PkiOptions& o);

// How the governance protects what crosses the wire (dds.protection). Both refuse
// unauthenticated participants and control joining, reading and writing every topic.
//  - kEncrypt: every RTPS message, discovery and liveliness encrypted and authenticated
//    (AES-GCM): a listener sees the participants' announcements and handshakes only;
//  - kSign: every RTPS message, discovery and liveliness authenticated (AES-GMAC), sent in
//    the clear: a listener reads, but cannot write or alter a sample.
enum class Protection { kSign, kEncrypt };
const char* Name(Protection p);
// The governance file a participant reads for `p`: governance.p7s (kEncrypt) or
// governance-sign.p7s (kSign).
std::string GovernanceFile(Protection p);

// The governance document for `p` on both domains.
std::string GovernanceXml(const PkiOptions& o, Protection p = Protection::kEncrypt);
// One grant per role, default DENY, valid from `not_before` to `not_after`
// ("2026-12-17T21:00:00").
std::string PermissionsXml(const PkiOptions& o, const std::string& not_before,
                           const std::string& not_after);

// Writes into `dir` (created if missing): ca.{key,cert}.pem, <role>.{key,cert}.pem,
// governance.{xml,p7s} (kEncrypt), governance-sign.{xml,p7s} (kSign), permissions.{xml,p7s}. Throws
// std::runtime_error, naming the file, on any failure, and refuses a `dir` that holds a CA
// already (a new CA would orphan every identity deployed from the old one).
void InitPki(const std::string& dir, const PkiOptions& o);

// An SROS2 keystore for the robots' ROS 2 domain (the layout `ros2 security create_keystore`
// and `create_enclave` make, which ROS 2 nodes read under ROS_SECURITY_KEYSTORE):
//   public/ca.cert.pem (identity_ca.cert.pem, permissions_ca.cert.pem link to it),
//   private/ca.key.pem (mode 0600; identity_ca.key.pem, permissions_ca.key.pem link to it),
//   enclaves/governance.{xml,p7s},
//   enclaves/<enclave>/{cert.pem, key.pem (0600), identity_ca.cert.pem, permissions_ca.cert.pem,
//                       governance.p7s, permissions.xml, permissions.p7s}
// with two enclaves (Ros2Enclaves): /ddq/bridge, the only one that may command a robot
// (cmd_vel, enable, estop, estop_reset), and /ddq/robots, the robots' nodes (and the twin,
// the ceiling camera), which read those and write the poses and layouts.
struct Ros2KeystoreOptions {
  int robots_domain = 0;  // ROS_DOMAIN_ID
  int days = 365;
};
std::vector<Role> Ros2Enclaves(int robots_domain);
// Throws std::runtime_error, naming the file, on a failure, and refuses a `dir` that holds a
// keystore's CA already.
void InitRos2Keystore(const std::string& dir, const Ros2KeystoreOptions& o);

// The files a participant reads, by what each is to Fast DDS's PKI-DH and Access-Permissions
// plugins, relative to its directory: the one place that names both layouts.
struct ParticipantFiles {
  std::string identity_ca, cert, key, permissions_ca, governance, permissions;
  std::vector<std::string> All() const;
};
// `ddq pki init`'s layout: one folder, a file stem per role, one CA for both purposes.
ParticipantFiles RoleFiles(const std::string& role, Protection p);
// An SROS2 enclave's directory (`ddq pki init --ros2`, `ros2 security create_enclave`).
ParticipantFiles EnclaveFiles();
// "" when `dir` holds every file of every DDS role for both protections (a complete
// `ddq pki init`), else the first missing one, named.
std::string MissingPkiFile(const std::string& dir);

}  // namespace ddq::pki
