#include "core/config/host_address.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <stdexcept>

#include "core/config/config.h"

namespace ddq {

bool IsIpv4Literal(const std::string& s) {
  in_addr a{};
  return inet_pton(AF_INET, s.c_str(), &a) == 1;
}

bool IsIpv6Literal(const std::string& s) {
  in6_addr a{};
  return inet_pton(AF_INET6, s.c_str(), &a) == 1;
}

std::vector<std::string> SystemResolve(const std::string& host, std::string* error) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  std::vector<std::string> out;
  if (rc != 0) {
    if (error) *error = gai_strerror(rc);
    return out;
  }
  for (const addrinfo* a = found; a; a = a->ai_next) {
    char text[INET6_ADDRSTRLEN] = {};
    if (a->ai_family == AF_INET)
      inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a->ai_addr)->sin_addr, text,
                sizeof(text));
    else if (a->ai_family == AF_INET6)
      inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(a->ai_addr)->sin6_addr, text,
                sizeof(text));
    else
      continue;
    if (std::find(out.begin(), out.end(), text) == out.end()) out.emplace_back(text);
  }
  freeaddrinfo(found);
  if (out.empty() && error) *error = "no IPv4 or IPv6 address";
  return out;
}

namespace {

std::string Joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& a : v) s += (s.empty() ? "" : ", ") + a;
  return s;
}

std::vector<std::string> Resolved(const std::string& host, const HostResolver& resolve,
                                  std::string* error) {
  std::vector<std::string> all = resolve(host, error);
  if (all.empty() && error->empty()) *error = "no address";
  return all;
}

}  // namespace

BindAddress ChooseBindAddress(const std::string& host, const char* what,
                              const HostResolver& resolve) {
  if (host.empty()) return {"0.0.0.0", false, ""};
  if (IsIpv4Literal(host)) return {host, false, ""};
  if (IsIpv6Literal(host)) return {host, true, ""};
  std::string error;
  const std::vector<std::string> all = Resolved(host, resolve, &error);
  if (all.empty())
    throw std::runtime_error(std::string(what) + ": host name '" + host + "' does not resolve (" +
                             error + ")");
  auto chosen = std::find_if(all.begin(), all.end(), IsIpv4Literal);
  if (chosen == all.end()) chosen = all.begin();
  BindAddress b{*chosen, IsIpv6Literal(*chosen), ""};
  b.note = "'" + host + "' is " + Joined(all) + ": bound " + b.address + " (" +
           (b.ipv6 ? "IPv6" : "IPv4") + (all.size() > 1 ? "; the others are not served)" : ")");
  return b;
}

std::string ResolveIpv4(const std::string& host, const char* key, const HostResolver& resolve) {
  if (IsIpv4Literal(host)) return host;
  std::string error;
  const std::vector<std::string> all = Resolved(host, resolve, &error);
  const auto v4 = std::find_if(all.begin(), all.end(), IsIpv4Literal);
  if (v4 == all.end())
    throw ConfigError(std::string("config key '") + key + "': host name '" + host +
                      "' does not resolve to an IPv4 address (" +
                      (all.empty() ? error : "it has only " + Joined(all)) + ")");
  return *v4;
}

std::string HostPort(const std::string& address, int port) {
  const bool bracket = address.find(':') != std::string::npos;
  return (bracket ? "[" + address + "]" : address) + ":" + std::to_string(port);
}

std::pair<std::string, int> SplitListen(const std::string& s, const char* what) {
  std::string host, port;
  if (!s.empty() && s.front() == '[') {
    const size_t close = s.find(']');
    if (close == std::string::npos || close + 1 >= s.size() || s[close + 1] != ':')
      throw ConfigError(std::string(what) + " '" + s + "': want [IPV6]:PORT, e.g. [::1]:8470");
    host = s.substr(1, close - 1);
    port = s.substr(close + 2);
    if (!IsIpv6Literal(host))
      throw ConfigError(std::string(what) + " '" + s + "': '" + host + "' is not an IPv6 address");
  } else {
    const size_t colon = s.rfind(':');
    if (colon == std::string::npos || s.find(':') != colon)
      throw ConfigError(std::string(what) + " '" + s +
                        "': want HOST:PORT, e.g. 127.0.0.1:8470 (an IPv6 address in brackets)");
    host = colon == 0 ? "127.0.0.1" : s.substr(0, colon);
    port = s.substr(colon + 1);
  }
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) > 65535)
    throw ConfigError(std::string(what) + " '" + s + "': the port must be 0-65535");
  return {host, std::stoi(port)};
}

}  // namespace ddq
