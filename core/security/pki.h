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

// The governance document: join access control, discovery, liveliness and RTPS protection, and
// every topic of both domains encrypted, with read and write access control.
std::string GovernanceXml(const PkiOptions& o);
// One grant per role, default DENY, valid from `not_before` to `not_after`
// ("2026-12-17T21:00:00").
std::string PermissionsXml(const PkiOptions& o, const std::string& not_before,
                           const std::string& not_after);

// Writes into `dir` (created if missing): ca.{key,cert}.pem, <role>.{key,cert}.pem,
// governance.xml and governance.p7s, permissions.xml and permissions.p7s. Throws
// std::runtime_error, naming the file, on any failure, and refuses a `dir` that holds a CA
// already (a new CA would orphan every identity deployed from the old one).
void InitPki(const std::string& dir, const PkiOptions& o);

}  // namespace ddq::pki
