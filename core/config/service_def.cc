#include "core/config/service_def.h"

#include <cctype>

namespace ddq {

const char* Name(DdsProfile p) { return p == DdsProfile::kCluster ? "cluster" : "local"; }
const char* Name(DdsProtection p) { return p == DdsProtection::kSign ? "sign" : "encrypt"; }
const char* Name(EpsilonSchedule e) { return e == EpsilonSchedule::kApex ? "apex" : "linear"; }

namespace {

bool IsIpv4(const std::string& s) { return IsIpv4Literal(s); }

// A host name as RFC 1123 spells one: dot-separated labels of letters, digits and '-', none
// starting or ending with '-', at most 63 characters each and 253 in all; the last one not all
// digits (so that "10.0.0.300" is a bad address, not a name).
bool IsHostName(const std::string& s) {
  if (s.empty() || s.size() > 253) return false;
  const std::string last = s.substr(s.rfind('.') == std::string::npos ? 0 : s.rfind('.') + 1);
  if (last.find_first_not_of("0123456789") == std::string::npos) return false;
  size_t start = 0;
  while (start <= s.size()) {
    size_t end = s.find('.', start);
    if (end == std::string::npos) end = s.size();
    const std::string label = s.substr(start, end - start);
    if (label.empty() || label.size() > 63 || label.front() == '-' || label.back() == '-')
      return false;
    for (char c : label)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') return false;
    start = end + 1;
  }
  return true;
}

std::string Trimmed(std::string s) {
  while (!s.empty() && s.front() == ' ') s.erase(s.begin());
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

// "a, b,c" -> {"a", "b", "c"}, every item an IPv4 address or a host name, else a ConfigError
// naming `key`.
std::vector<std::string> ParseHostList(const std::string& list, const char* key) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= list.size()) {
    size_t end = list.find(',', start);
    if (end == std::string::npos) end = list.size();
    std::string item = Trimmed(list.substr(start, end - start));
    if (!IsIpv4(item) && !IsHostName(item))
      throw ConfigError(std::string("config key '") + key + "': '" + item +
                        "' is neither an IPv4 address nor a host name");
    out.push_back(item);
    start = end + 1;
  }
  return out;
}

std::vector<std::string> ResolveAll(const std::string& list, const char* key,
                                    const HostResolver& resolve) {
  std::vector<std::string> out;
  for (const std::string& h : ParseHostList(list, key)) out.push_back(ResolveIpv4(h, key, resolve));
  return out;
}

// "host:port" split and checked, unresolved.
std::pair<std::string, int> SplitHostPort(const std::string& s) {
  const size_t colon = s.rfind(':');
  const std::string host = colon == std::string::npos ? "" : s.substr(0, colon);
  const std::string port = colon == std::string::npos ? "" : s.substr(colon + 1);
  int p = 0;
  bool digits = !port.empty() && port.size() <= 5;
  for (char c : port) digits = digits && c >= '0' && c <= '9';
  if (digits) p = std::stoi(port);
  if ((!IsIpv4(host) && !IsHostName(host)) || !digits || p < 1 || p > 65535)
    throw ConfigError("config key 'dds.discovery_server': '" + s +
                      "' is not host:port (e.g. 127.0.0.1:11811 or node01:11811)");
  return {host, p};
}

}  // namespace

std::vector<std::string> ParseInterfaces(const std::string& list, const HostResolver& resolve) {
  return ResolveAll(list, "dds.interfaces", resolve);
}

std::vector<std::string> ParseInitialPeers(const std::string& list, const HostResolver& resolve) {
  if (list.empty()) return {};
  return ResolveAll(list, "dds.initial_peers", resolve);
}

std::pair<std::string, int> ParseHostPort(const std::string& s, const HostResolver& resolve) {
  auto [host, port] = SplitHostPort(s);
  return {ResolveIpv4(host, "dds.discovery_server", resolve), port};
}

// Syntax only: a host name is resolved where a participant is made, on the host that uses it.
void ValidateDdsDef(const DdsDef& d) {
  ParseHostList(d.interfaces, "dds.interfaces");
  SplitHostPort(d.discovery_server);
  if (!d.initial_peers.empty()) ParseHostList(d.initial_peers, "dds.initial_peers");
}

uint64_t LearnerIdOf(const ServiceDef& d) {
  if (d.learner_id.empty()) return 0;
  if (d.learner_id.size() > 16 ||
      d.learner_id.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
    throw ConfigError("service.learner_id '" + d.learner_id +
                      "' is not a learner id (up to 16 hex digits, as in <out>/run.json)");
  return std::stoull(d.learner_id, nullptr, 16);
}

void ValidateServiceDef(const ServiceDef& d) {
  LearnerIdOf(d);
  if (d.run_id.size() > 64)
    throw ConfigError("service.run_id has " + std::to_string(d.run_id.size()) +
                      " characters; at most 64");
  for (char c : d.run_id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-')
      throw ConfigError("service.run_id '" + d.run_id + "' holds '" + std::string(1, c) +
                        "'; only letters, digits, '.', '_' and '-' are allowed");
}

}  // namespace ddq
