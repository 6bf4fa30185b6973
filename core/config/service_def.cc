#include "core/config/service_def.h"

#include <arpa/inet.h>

#include <cctype>

namespace ddq {

const char* Name(DdsProfile p) { return p == DdsProfile::kCluster ? "cluster" : "local"; }
const char* Name(EpsilonSchedule e) { return e == EpsilonSchedule::kApex ? "apex" : "linear"; }

namespace {
bool IsIpv4(const std::string& s) {
  in_addr a{};
  return inet_pton(AF_INET, s.c_str(), &a) == 1;
}
}  // namespace

namespace {
// "a, b,c" -> {"a", "b", "c"}, every item an IPv4 address, else a ConfigError naming `key`.
std::vector<std::string> ParseIpv4List(const std::string& list, const char* key) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= list.size()) {
    size_t end = list.find(',', start);
    if (end == std::string::npos) end = list.size();
    std::string item = list.substr(start, end - start);
    while (!item.empty() && item.front() == ' ') item.erase(item.begin());
    while (!item.empty() && item.back() == ' ') item.pop_back();
    if (!IsIpv4(item))
      throw ConfigError(std::string("config key '") + key + "': '" + item +
                        "' is not an IPv4 address");
    out.push_back(item);
    start = end + 1;
  }
  return out;
}
}  // namespace

std::vector<std::string> ParseInterfaces(const std::string& list) {
  return ParseIpv4List(list, "dds.interfaces");
}

std::vector<std::string> ParseInitialPeers(const std::string& list) {
  if (list.empty()) return {};
  return ParseIpv4List(list, "dds.initial_peers");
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
  ParseInitialPeers(d.initial_peers);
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
