// Host names to addresses, the same way in every place that takes one (the metrics pages, the
// model server's --listen, the dds.* hosts).
//
// A stock Debian /etc/hosts lists `::1 localhost` beside `127.0.0.1 localhost`, and the system
// resolver answers ::1 first. A server that binds "the first address" of a name then listens on
// ::1 while a client that was told 127.0.0.1 dials IPv4. So a server here never binds a name:
// it resolves it once (ChooseBindAddress), binds the numeric address it chose, logs the choice
// and advertises that address, so that whoever reads its endpoint dials what was bound. Clients
// that are given a name (httplib, Prometheus) try each of its addresses in turn.
//
// The resolver is a parameter so that tests resolve without DNS.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace ddq {

// A name's addresses in numeric form, in the resolver's order, duplicates removed. On failure:
// empty, with `*error` saying why.
using HostResolver =
    std::function<std::vector<std::string>(const std::string& host, std::string* error)>;

// getaddrinfo (AF_UNSPEC): /etc/hosts, then DNS as nsswitch.conf says.
std::vector<std::string> SystemResolve(const std::string& host, std::string* error);

bool IsIpv4Literal(const std::string& s);
bool IsIpv6Literal(const std::string& s);

struct BindAddress {
  std::string address;  // numeric: "127.0.0.1", "::1", "0.0.0.0" (every IPv4 interface) or "::"
  bool ipv6 = false;
  // One line for the log when a name was resolved: "'localhost' is 127.0.0.1, ::1: bound
  // 127.0.0.1 (IPv4; the others are not served)"; "" for a numeric address.
  std::string note;
};

// The one address to bind for `host`: a numeric address as it is ("" means 0.0.0.0); a name,
// its first IPv4 address if it has one (the training domain's DDS is IPv4 only, and so is a
// default metrics or model-server address), else its first IPv6 address. Throws
// std::runtime_error naming `what` and the host when it does not resolve.
BindAddress ChooseBindAddress(const std::string& host, const char* what,
                              const HostResolver& resolve = SystemResolve);

// `host` itself when it is an IPv4 address; else the first IPv4 address it resolves to. Throws
// ConfigError naming `key` and the host when it has none.
std::string ResolveIpv4(const std::string& host, const char* key,
                        const HostResolver& resolve = SystemResolve);

// "1.2.3.4:80", "[::1]:80": an address and port as a URL or a Prometheus target spells them.
std::string HostPort(const std::string& address, int port);

// "HOST:PORT" or "[IPV6]:PORT" -> (host, port), unresolved; ":PORT" means 127.0.0.1. Throws
// ConfigError naming `what` when it is neither.
std::pair<std::string, int> SplitListen(const std::string& s, const char* what);

}  // namespace ddq
