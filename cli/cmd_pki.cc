// ddq pki init DIR: the files DDS Security needs (core/security/pki.h): a CA, one identity per
// role, and the signed governance and permissions documents. docs/SECURITY.md says how they are
// deployed, and what is not wired up yet.
#include <iostream>
#include <memory>
#include <string>

#include "cli/cli.h"
#include "core/security/pki.h"

namespace ddq::cli {
namespace {

void RegisterPkiInit(CLI::App* pki) {
  auto* cmd = pki->add_subcommand(
      "init", "create a CA, an identity per role, and signed governance and permissions");
  struct Args {
    std::string dir;
    pki::PkiOptions o;
    bool ros2 = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("dir", a->dir, "directory to create them in (refused if it holds a CA)")
      ->required();
  cmd->add_option("--training-domain", a->o.training_domain, "the training domain (dds.domain)")
      ->check(CLI::Range(0, 231));
  cmd->add_option("--robots-domain", a->o.robots_domain, "the robots' domain (ROS_DOMAIN_ID)")
      ->check(CLI::Range(0, 231));
  cmd->add_option("--days", a->o.days, "validity of the certificates and grants")
      ->check(CLI::Range(1, 3650));
  cmd->add_option("--server-name", a->o.server_names,
                  "subject alternative names of the model server's TLS certificate "
                  "(DNS:host or IP:address; default DNS:localhost IP:127.0.0.1)");
  cmd->add_flag("--ros2", a->ros2,
                "write an SROS2 keystore for the robots' domain instead (enclaves /ddq/bridge and "
                "/ddq/robots; ROS_SECURITY_KEYSTORE=DIR)");
  cmd->callback([a] {
    if (a->ros2) {
      pki::InitRos2Keystore(a->dir, {a->o.robots_domain, a->o.days});
      std::cout << "wrote an SROS2 keystore (public/, private/ca.key.pem: keep it offline, "
                   "enclaves/governance.p7s) with the enclaves";
      for (const pki::Role& r : pki::Ros2Enclaves(a->o.robots_domain)) std::cout << " " << r.name;
      std::cout << " for the robots' domain " << a->o.robots_domain << " in " << a->dir
                << "\n(on a robot: ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce "
                   "ROS_SECURITY_KEYSTORE="
                << a->dir << " ROS_SECURITY_ENCLAVE_OVERRIDE=/ddq/robots)\n";
      return;
    }
    pki::InitPki(a->dir, a->o);
    std::cout << "wrote a CA (ca.cert.pem, ca.key.pem: keep the key offline), identities for";
    for (const pki::Role& r : pki::Roles(a->o)) std::cout << " " << r.name;
    std::cout << ", and governance.p7s, governance-sign.p7s and permissions.p7s (training domain "
              << a->o.training_domain << ", robots' domain " << a->o.robots_domain << ") in "
              << a->dir << "\n";
  });
}

}  // namespace

void RegisterPkiCommands(CLI::App& app) {
  auto* pki = app.add_subcommand("pki", "DDS Security files: pki init DIR");
  pki->require_subcommand(1);
  RegisterPkiInit(pki);
}

}  // namespace ddq::cli
