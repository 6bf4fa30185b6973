#include "core/security/pki.h"

#include <openssl/bio.h>
#include <openssl/ec.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <ctime>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include "core/io/files.h"

namespace ddq::pki {
namespace {

namespace fs = std::filesystem;

const char* const kTransitions = "ddq/transitions";
const char* const kMemberTransitions = "ddq/transitions.m*";  // a learner group's other members
const char* const kEpisodes = "ddq/episodes";
const char* const kWeights = "ddq/weights";
const char* const kStatus = "ddq/learner_status";

struct Free {
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(X509* p) const { X509_free(p); }
  void operator()(BIO* p) const { BIO_free(p); }
  void operator()(PKCS7* p) const { PKCS7_free(p); }
};
using Key = std::unique_ptr<EVP_PKEY, Free>;
using Cert = std::unique_ptr<X509, Free>;
using Bio = std::unique_ptr<BIO, Free>;

// The newest libcrypto error, for a message.
[[noreturn]] void Fail(const std::string& what) {
  char buf[256] = "";
  ERR_error_string_n(ERR_get_error(), buf, sizeof buf);
  throw std::runtime_error("pki: " + what + (buf[0] ? std::string(": ") + buf : std::string()));
}

Key NewKey() {
  Key k(EVP_EC_gen("P-256"));
  if (!k) Fail("cannot generate an EC P-256 key");
  return k;
}

void AddExt(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str());
  if (!ext || !X509_add_ext(cert, ext, -1)) {
    X509_EXTENSION_free(ext);
    Fail("cannot add the extension " + value);
  }
  X509_EXTENSION_free(ext);
}

// "CN=ddq-learner,O=ddq" (RFC 2253: the last RDN first) -> O=ddq, then CN=ddq-learner.
void SetSubject(X509* cert, const std::string& rfc2253) {
  std::vector<std::pair<std::string, std::string>> rdns;
  size_t start = 0;
  while (start < rfc2253.size()) {
    const size_t comma = rfc2253.find(',', start);
    const std::string part = rfc2253.substr(start, comma - start);
    const size_t eq = part.find('=');
    if (eq == std::string::npos) Fail("bad subject " + rfc2253);
    rdns.emplace_back(part.substr(0, eq), part.substr(eq + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  X509_NAME* name = X509_get_subject_name(cert);
  for (auto it = rdns.rbegin(); it != rdns.rend(); ++it)
    if (!X509_NAME_add_entry_by_txt(name, it->first.c_str(), MBSTRING_ASC,
                                    reinterpret_cast<const unsigned char*>(it->second.c_str()), -1,
                                    -1, 0))
      Fail("bad subject " + rfc2253);
}

// A certificate for `key`, issued by (issuer, issuer_key), or self-signed when issuer is null.
Cert MakeCert(EVP_PKEY* key, const std::string& subject, X509* issuer, EVP_PKEY* issuer_key,
              long serial, int days, const std::vector<std::string>& alt_names) {
  Cert c(X509_new());
  if (!c) Fail("cannot allocate a certificate");
  X509_set_version(c.get(), 2);
  ASN1_INTEGER_set(X509_get_serialNumber(c.get()), serial);
  X509_gmtime_adj(X509_getm_notBefore(c.get()), 0);
  X509_gmtime_adj(X509_getm_notAfter(c.get()), long(days) * 86400);
  X509_set_pubkey(c.get(), key);
  SetSubject(c.get(), subject);
  X509* signer = issuer ? issuer : c.get();
  X509_set_issuer_name(c.get(), X509_get_subject_name(signer));
  const bool ca = issuer == nullptr;
  AddExt(c.get(), signer, NID_basic_constraints, ca ? "critical,CA:TRUE" : "critical,CA:FALSE");
  AddExt(c.get(), signer, NID_key_usage,
         ca ? "critical,digitalSignature,keyCertSign,cRLSign"
            : "critical,digitalSignature,keyAgreement");
  AddExt(c.get(), signer, NID_subject_key_identifier, "hash");
  if (!ca) AddExt(c.get(), signer, NID_authority_key_identifier, "keyid:always");
  if (!alt_names.empty()) {
    std::string san;
    for (const std::string& n : alt_names) san += (san.empty() ? "" : ",") + n;
    AddExt(c.get(), signer, NID_subject_alt_name, san);
    AddExt(c.get(), signer, NID_ext_key_usage, "serverAuth");
  }
  if (!X509_sign(c.get(), issuer ? issuer_key : key, EVP_sha256()))
    Fail("cannot sign the certificate of " + subject);
  return c;
}

std::string BioText(BIO* b) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(b, &data);
  return std::string(data, size_t(n));
}

std::string KeyPem(EVP_PKEY* k) {
  Bio b(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_PrivateKey(b.get(), k, nullptr, nullptr, 0, nullptr, nullptr))
    Fail("cannot write a key");
  return BioText(b.get());
}

std::string CertPem(X509* c) {
  Bio b(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_X509(b.get(), c)) Fail("cannot write a certificate");
  return BioText(b.get());
}

// `text` signed by the CA as S/MIME, clear-signed (what `openssl smime -sign -text` writes).
std::string SmimeSign(const std::string& text, X509* ca, EVP_PKEY* ca_key) {
  const int flags = PKCS7_DETACHED | PKCS7_TEXT;
  Bio in(BIO_new_mem_buf(text.data(), int(text.size())));
  std::unique_ptr<PKCS7, Free> p7(PKCS7_sign(ca, ca_key, nullptr, in.get(), flags));
  if (!p7) Fail("cannot sign a document");
  Bio again(BIO_new_mem_buf(text.data(), int(text.size())));
  Bio out(BIO_new(BIO_s_mem()));
  if (!SMIME_write_PKCS7(out.get(), p7.get(), again.get(), flags)) Fail("cannot write S/MIME");
  return BioText(out.get());
}

std::string IsoUtc(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string Topics(const std::vector<std::string>& names, const std::string& indent) {
  std::string s = indent + "<topics>\n";
  for (const std::string& n : names) s += indent + "  <topic>" + n + "</topic>\n";
  return s + indent + "</topics>\n";
}

const char* const kXmlHead =
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\"\n";

}  // namespace

std::vector<Role> Roles(const PkiOptions& o) {
  const int t = o.training_domain, r = o.robots_domain;
  const std::vector<std::string> robot_inputs = {"rt/robot*/pose", "rt/robot*/enable",
                                                 "rt/team*/layout", "rt/estop", "rt/estop_reset"};
  return {
      {"learner",
       "CN=ddq-learner,O=ddq",
       {{t, {kWeights, kStatus}, {kTransitions, kMemberTransitions, kEpisodes, kStatus}}}},
      {"actor",
       "CN=ddq-actor,O=ddq",
       {{t, {kTransitions, kMemberTransitions, kEpisodes}, {kWeights, kStatus}}}},
      // `ddq train` reads the status for its progress line and its stall check.
      {"launcher", "CN=ddq-launcher,O=ddq", {{t, {}, {kStatus}}}},
      {"bridge",
       "CN=ddq-bridge,O=ddq",
       {{t, {}, {kWeights, kStatus}},
        {r, {"rt/robot*/cmd_vel", "rt/bridge/status"}, robot_inputs}}},
      // The twin stands for the robots, their camera and the operator's e-stop.
      {"twin", "CN=ddq-twin,O=ddq", {{r, robot_inputs, {"rt/robot*/cmd_vel", "rt/bridge/status"}}}},
      {"model-server", "CN=ddq-model-server,O=ddq", {}},
  };
}

const char* Name(Protection p) { return p == Protection::kSign ? "sign" : "encrypt"; }

std::string GovernanceFile(Protection p) {
  return p == Protection::kSign ? "governance-sign.p7s" : "governance.p7s";
}

std::vector<std::string> ParticipantFiles::All() const {
  return {identity_ca, cert, key, permissions_ca, governance, permissions};
}

ParticipantFiles RoleFiles(const std::string& role, Protection p) {
  return {"ca.cert.pem", role + ".cert.pem", role + ".key.pem",
          "ca.cert.pem", GovernanceFile(p),  "permissions.p7s"};
}

ParticipantFiles EnclaveFiles() {
  return {"identity_ca.cert.pem",    "cert.pem",       "key.pem",
          "permissions_ca.cert.pem", "governance.p7s", "permissions.p7s"};
}

std::string MissingPkiFile(const std::string& dir) {
  for (const Role& role : Roles(PkiOptions{})) {
    if (role.rules.empty()) continue;  // the model server has no DDS identity to check here
    for (Protection p : {Protection::kSign, Protection::kEncrypt})
      for (const std::string& f : RoleFiles(role.name, p).All())
        if (!fs::is_regular_file(dir + "/" + f)) return dir + "/" + f;
  }
  return "";
}

std::string GovernanceXml(const PkiOptions& o, Protection p) {
  // Each RTPS message carries a GMAC (sign) or is encrypted with AES-GCM (encrypt), which
  // covers every submessage in it, so the samples need no second pass of their own: on one hop
  // with no relay or persistence service in between, payload protection would only repeat the
  // message's (encrypting both measured 0.64 M transitions/s of ingest against 2.2 without
  // security, docs/SECURITY.md "Costs").
  const std::string message = p == Protection::kSign ? "SIGN" : "ENCRYPT";
  const std::string sample = "NONE";
  std::string s = std::string(kXmlHead) +
                  "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/"
                  "20170901/omg_shared_ca_governance.xsd\">\n"
                  "  <domain_access_rules>\n";
  for (int domain : {o.training_domain, o.robots_domain}) {
    s += "    <domain_rule>\n"
         "      <domains><id>" +
         std::to_string(domain) +
         "</id></domains>\n"
         "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
         "      <enable_join_access_control>true</enable_join_access_control>\n"
         "      <discovery_protection_kind>" +
         message +
         "</discovery_protection_kind>\n"
         "      <liveliness_protection_kind>" +
         message +
         "</liveliness_protection_kind>\n"
         "      <rtps_protection_kind>" +
         message +
         "</rtps_protection_kind>\n"
         "      <topic_access_rules>\n"
         "        <topic_rule>\n"
         "          <topic_expression>*</topic_expression>\n"
         "          <enable_discovery_protection>true</enable_discovery_protection>\n"
         "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
         "          <enable_read_access_control>true</enable_read_access_control>\n"
         "          <enable_write_access_control>true</enable_write_access_control>\n"
         "          <metadata_protection_kind>" +
         sample +
         "</metadata_protection_kind>\n"
         "          <data_protection_kind>" +
         sample +
         "</data_protection_kind>\n"
         "        </topic_rule>\n"
         "      </topic_access_rules>\n"
         "    </domain_rule>\n";
    if (o.robots_domain == o.training_domain) break;
  }
  return s + "  </domain_access_rules>\n</dds>\n";
}

namespace {

// One grant per role, default DENY.
std::string GrantsXml(const std::vector<Role>& roles, const std::string& not_before,
                      const std::string& not_after) {
  std::string s = std::string(kXmlHead) +
                  "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/"
                  "20170901/omg_shared_ca_permissions.xsd\">\n"
                  "  <permissions>\n";
  for (const Role& role : roles) {
    s += "    <grant name=\"" + role.name + "\">\n      <subject_name>" + role.subject +
         "</subject_name>\n      <validity>\n        <not_before>" + not_before +
         "</not_before>\n        <not_after>" + not_after + "</not_after>\n      </validity>\n";
    for (const TopicRule& rule : role.rules) {
      s += "      <allow_rule>\n        <domains><id>" + std::to_string(rule.domain) +
           "</id></domains>\n";
      if (!rule.publish.empty())
        s += "        <publish>\n" + Topics(rule.publish, "          ") + "        </publish>\n";
      if (!rule.subscribe.empty())
        s += "        <subscribe>\n" + Topics(rule.subscribe, "          ") +
             "        </subscribe>\n";
      s += "      </allow_rule>\n";
    }
    s += "      <default>DENY</default>\n    </grant>\n";
  }
  return s + "  </permissions>\n</dds>\n";
}

}  // namespace

std::string PermissionsXml(const PkiOptions& o, const std::string& not_before,
                           const std::string& not_after) {
  return GrantsXml(Roles(o), not_before, not_after);
}

std::vector<Role> Ros2Enclaves(int robots_domain) {
  const int r = robots_domain;
  // What only the robot PC (the bridge, and the operator's tools in its enclave) may say.
  const std::vector<std::string> commands = {"rt/robot*/cmd_vel", "rt/robot*/enable", "rt/estop",
                                             "rt/estop_reset"};
  // A ROS 2 node's own topics and services (its log, parameters and parameter services).
  const std::vector<std::string> node_out = {"rt/rosout", "rt/parameter_events", "rr/*"};
  const std::vector<std::string> node_in = {"rt/parameter_events", "rq/*"};
  std::vector<std::string> bridge_out = commands, robots_out = node_out, robots_in = node_in;
  bridge_out.push_back("rt/bridge/status");
  for (const char* t : {"rt/robot*/pose", "rt/team*/layout"}) robots_out.push_back(t);
  for (const std::string& t : commands) robots_in.push_back(t);
  robots_in.push_back("rt/bridge/status");
  return {
      {"/ddq/bridge",
       "CN=/ddq/bridge",
       {{r,
         bridge_out,
         {"rt/robot*/pose", "rt/robot*/enable", "rt/team*/layout", "rt/estop", "rt/estop_reset"}}}},
      {"/ddq/robots", "CN=/ddq/robots", {{r, robots_out, robots_in}}},
  };
}

void InitRos2Keystore(const std::string& dir, const Ros2KeystoreOptions& o) {
  if (fs::exists(dir + "/public/ca.cert.pem") || fs::exists(dir + "/private/ca.key.pem"))
    throw std::runtime_error("pki: " + dir +
                             " holds an SROS2 keystore's CA already; a new one would orphan "
                             "every enclave it issued (use another directory, or delete it)");
  for (const char* sub : {"public", "private", "enclaves"}) fs::create_directories(dir + "/" + sub);
  fs::permissions(dir + "/private", fs::perms::owner_all, fs::perm_options::replace);
  const Key ca_key = NewKey();
  const Cert ca = MakeCert(ca_key.get(), "CN=ddq-sros2-ca,O=ddq", nullptr, nullptr, 1, o.days, {});
  WriteFileAtomic(dir + "/public/ca.cert.pem", {CertPem(ca.get())});
  WriteFileAtomic(dir + "/private/ca.key.pem", {KeyPem(ca_key.get())}, 0600);
  // One CA for identities and permissions, as `ros2 security create_keystore` makes it.
  for (const char* link : {"identity_ca", "permissions_ca"}) {
    fs::create_symlink("ca.cert.pem", dir + "/public/" + std::string(link) + ".cert.pem");
    fs::create_symlink("ca.key.pem", dir + "/private/" + std::string(link) + ".key.pem");
  }
  PkiOptions domain;
  domain.training_domain = domain.robots_domain = o.robots_domain;
  const std::string governance = GovernanceXml(domain, Protection::kEncrypt);
  WriteFileAtomic(dir + "/enclaves/governance.xml", {governance});
  WriteFileAtomic(dir + "/enclaves/governance.p7s",
                  {SmimeSign(governance, ca.get(), ca_key.get())});
  const std::time_t now = std::time(nullptr);
  long serial = 2;
  for (const Role& enclave : Ros2Enclaves(o.robots_domain)) {
    const std::string e = dir + "/enclaves" + enclave.name;
    fs::create_directories(e);
    const Key key = NewKey();
    const Cert cert =
        MakeCert(key.get(), enclave.subject, ca.get(), ca_key.get(), serial++, o.days, {});
    WriteFileAtomic(e + "/key.pem", {KeyPem(key.get())}, 0600);
    WriteFileAtomic(e + "/cert.pem", {CertPem(cert.get())});
    const std::string permissions =
        GrantsXml({enclave}, IsoUtc(now), IsoUtc(now + std::time_t(o.days) * 86400));
    WriteFileAtomic(e + "/permissions.xml", {permissions});
    WriteFileAtomic(e + "/permissions.p7s", {SmimeSign(permissions, ca.get(), ca_key.get())});
    // The enclave's links to the keystore's shared files, relative as SROS2 makes them.
    const std::string up = fs::relative(dir, e).string();
    fs::create_symlink(up + "/public/identity_ca.cert.pem", e + "/identity_ca.cert.pem");
    fs::create_symlink(up + "/public/permissions_ca.cert.pem", e + "/permissions_ca.cert.pem");
    fs::create_symlink(up + "/enclaves/governance.p7s", e + "/governance.p7s");
  }
}

void InitPki(const std::string& dir, const PkiOptions& o) {
  if (fs::exists(dir + "/ca.key.pem") || fs::exists(dir + "/ca.cert.pem"))
    throw std::runtime_error("pki: " + dir +
                             " holds a CA already; a new one would orphan every identity it "
                             "issued (use another directory, or delete it first)");
  fs::create_directories(dir);
  const Key ca_key = NewKey();
  const Cert ca = MakeCert(ca_key.get(), "CN=ddq-ca,O=ddq", nullptr, nullptr, 1, o.days, {});
  WriteFileAtomic(dir + "/ca.key.pem", {KeyPem(ca_key.get())}, 0600);
  WriteFileAtomic(dir + "/ca.cert.pem", {CertPem(ca.get())});
  long serial = 2;
  for (const Role& role : Roles(o)) {
    const Key key = NewKey();
    const Cert cert =
        MakeCert(key.get(), role.subject, ca.get(), ca_key.get(), serial++, o.days,
                 role.name == "model-server" ? o.server_names : std::vector<std::string>{});
    WriteFileAtomic(dir + "/" + role.name + ".key.pem", {KeyPem(key.get())}, 0600);
    WriteFileAtomic(dir + "/" + role.name + ".cert.pem", {CertPem(cert.get())});
  }
  const std::time_t now = std::time(nullptr);
  const std::string permissions =
      PermissionsXml(o, IsoUtc(now), IsoUtc(now + std::time_t(o.days) * 86400));
  for (Protection p : {Protection::kEncrypt, Protection::kSign}) {
    const std::string governance = GovernanceXml(o, p);
    const std::string stem = dir + "/" + GovernanceFile(p).substr(0, GovernanceFile(p).size() - 4);
    WriteFileAtomic(stem + ".xml", {governance});
    WriteFileAtomic(stem + ".p7s", {SmimeSign(governance, ca.get(), ca_key.get())});
  }
  WriteFileAtomic(dir + "/permissions.xml", {permissions});
  WriteFileAtomic(dir + "/permissions.p7s", {SmimeSign(permissions, ca.get(), ca_key.get())});
}

}  // namespace ddq::pki
