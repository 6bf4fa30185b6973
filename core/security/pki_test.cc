// The DDS Security files: certificates that chain to the CA, documents whose S/MIME signature
// verifies, and grants that give each role only its own topics.
#include "core/security/pki.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/temp_tree.h"

namespace ddq::pki {
namespace {

namespace fs = std::filesystem;

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class PkiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::OwnedDir("pki");
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // `openssl ...` with its output in a file; its exit code (77 when there is no openssl).
  int Openssl(const std::string& args, std::string* out = nullptr) {
    if (std::system("command -v openssl >/dev/null 2>&1") != 0) return 77;
    const std::string path = dir_ + "/openssl.out";
    const int st = std::system(("openssl " + args + " >" + path + " 2>&1").c_str());
    if (out) *out = Read(path);
    return WEXITSTATUS(st);
  }
  std::string dir_;
};

TEST_F(PkiTest, EveryIdentityChainsToTheCaAndKeysArePrivate) {
  InitPki(dir_, {});
  for (const Role& role : Roles({})) {
    const std::string cert = dir_ + "/" + role.name + ".cert.pem";
    std::string out;
    const int rc = Openssl("verify -CAfile " + dir_ + "/ca.cert.pem " + cert, &out);
    if (rc == 77) GTEST_SKIP() << "no openssl command to check with";
    EXPECT_EQ(rc, 0) << out;
    Openssl("x509 -noout -subject -nameopt RFC2253 -in " + cert, &out);
    EXPECT_NE(out.find(role.subject), std::string::npos) << out;
    struct stat st {};
    ASSERT_EQ(stat((dir_ + "/" + role.name + ".key.pem").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u) << role.name;
  }
  std::string out;
  Openssl("x509 -noout -ext subjectAltName -in " + dir_ + "/model-server.cert.pem", &out);
  EXPECT_NE(out.find("127.0.0.1"), std::string::npos) << out;
}

TEST_F(PkiTest, TheDocumentsAreSignedByTheCa) {
  InitPki(dir_, {});
  for (const char* doc : {"governance", "governance-sign", "permissions"}) {
    std::string out;
    const int rc = Openssl("smime -verify -text -CAfile " + dir_ + "/ca.cert.pem -in " + dir_ +
                               "/" + doc + ".p7s -out " + dir_ + "/" + doc + ".verified",
                           &out);
    if (rc == 77) GTEST_SKIP() << "no openssl command to check with";
    EXPECT_EQ(rc, 0) << doc << ": " << out;
    // S/MIME text mode signs the canonical form, with CRLF line ends.
    std::string verified = Read(dir_ + "/" + doc + ".verified");
    std::erase(verified, '\r');
    EXPECT_EQ(verified, Read(dir_ + "/" + doc + ".xml")) << doc;
  }
  EXPECT_EQ(MissingPkiFile(dir_), "");
  // Sign protects every message with a MAC and sends it in the clear; encrypt encrypts it.
  const std::string sign = Read(dir_ + "/governance-sign.xml");
  const std::string encrypt = Read(dir_ + "/governance.xml");
  EXPECT_NE(sign.find("<rtps_protection_kind>SIGN</rtps_protection_kind>"), std::string::npos);
  EXPECT_EQ(sign.find("ENCRYPT"), std::string::npos);
  EXPECT_NE(encrypt.find("<rtps_protection_kind>ENCRYPT</rtps_protection_kind>"),
            std::string::npos);
  EXPECT_NE(encrypt.find("<discovery_protection_kind>ENCRYPT</discovery_protection_kind>"),
            std::string::npos);
  for (const std::string& doc : {sign, encrypt})
    EXPECT_NE(doc.find("<allow_unauthenticated_participants>false"), std::string::npos);
  std::filesystem::remove(dir_ + "/governance-sign.p7s");
  EXPECT_EQ(MissingPkiFile(dir_), dir_ + "/governance-sign.p7s");
  // A tampered document does not verify.
  std::string p7s = Read(dir_ + "/permissions.p7s");
  const size_t at = p7s.find("ddq/transitions");
  ASSERT_NE(at, std::string::npos);
  p7s.replace(at, 15, "ddq/weights    ");
  std::ofstream(dir_ + "/tampered.p7s") << p7s;
  EXPECT_NE(Openssl("smime -verify -text -CAfile " + dir_ + "/ca.cert.pem -in " + dir_ +
                    "/tampered.p7s -out /dev/null"),
            0);
}

// The grant of `role` in the permissions document.
std::string Grant(const std::string& permissions, const std::string& role) {
  const size_t from = permissions.find("<grant name=\"" + role + "\">");
  const size_t to = permissions.find("</grant>", from);
  return from == std::string::npos ? "" : permissions.substr(from, to - from);
}

// The <publish> part of a grant's rule for `domain`.
std::string Publishes(const std::string& grant, int domain) {
  const size_t rule = grant.find("<domains><id>" + std::to_string(domain) + "</id></domains>");
  if (rule == std::string::npos) return "";
  const size_t end = grant.find("</allow_rule>", rule);
  const std::string body = grant.substr(rule, end - rule);
  const size_t from = body.find("<publish>");
  return from == std::string::npos ? "" : body.substr(from, body.find("</publish>") - from);
}

TEST_F(PkiTest, EachRolePublishesOnlyItsOwnTopics) {
  PkiOptions o;
  o.training_domain = 42;
  o.robots_domain = 0;
  const std::string p = PermissionsXml(o, "2026-12-17T00:00:00", "2027-12-17T00:00:00");
  const std::string actor = Publishes(Grant(p, "actor"), 42);
  EXPECT_NE(actor.find("ddq/transitions"), std::string::npos);
  EXPECT_NE(actor.find("ddq/episodes"), std::string::npos);
  EXPECT_EQ(actor.find("ddq/weights"), std::string::npos);
  EXPECT_EQ(actor.find("ddq/learner_status"), std::string::npos);
  const std::string learner = Publishes(Grant(p, "learner"), 42);
  EXPECT_NE(learner.find("ddq/weights"), std::string::npos);
  EXPECT_NE(learner.find("ddq/learner_status"), std::string::npos);
  EXPECT_EQ(learner.find("ddq/transitions"), std::string::npos);
  // On the robots' domain only the bridge publishes cmd_vel.
  for (const Role& r : Roles(o)) {
    const bool commands = Publishes(Grant(p, r.name), 0).find("cmd_vel") != std::string::npos;
    EXPECT_EQ(commands, r.name == "bridge") << r.name;
    EXPECT_NE(Grant(p, r.name).find("<default>DENY</default>"), std::string::npos) << r.name;
    EXPECT_NE(Grant(p, r.name).find("<subject_name>" + r.subject), std::string::npos);
  }
  EXPECT_EQ(Publishes(Grant(p, "launcher"), 42), "");
  const std::string g = GovernanceXml(o);
  EXPECT_NE(g.find("<domains><id>42</id></domains>"), std::string::npos);
  EXPECT_NE(g.find("<domains><id>0</id></domains>"), std::string::npos);
  EXPECT_NE(g.find("<rtps_protection_kind>ENCRYPT</rtps_protection_kind>"), std::string::npos);
  EXPECT_NE(g.find("<allow_unauthenticated_participants>false"), std::string::npos);
}

TEST_F(PkiTest, ADirectoryWithACaIsNeverOverwritten) {
  InitPki(dir_, {});
  const std::string ca = Read(dir_ + "/ca.cert.pem");
  try {
    InitPki(dir_, {});
    FAIL() << "a second init overwrote the CA";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("holds a CA already"), std::string::npos) << e.what();
  }
  EXPECT_EQ(Read(dir_ + "/ca.cert.pem"), ca);
}

}  // namespace
}  // namespace ddq::pki
