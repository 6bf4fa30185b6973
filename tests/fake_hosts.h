// Name resolution for tests, from a fixed table and with no DNS: the HostResolver that
// core/config/host_address.h takes. A name the table does not list fails as an unknown name does.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/config/host_address.h"

namespace ddq::testing {

inline HostResolver HostTable(std::map<std::string, std::vector<std::string>> table) {
  return [table = std::move(table)](const std::string& host, std::string* error) {
    const auto it = table.find(host);
    if (it == table.end()) {
      *error = "Name or service not known";
      return std::vector<std::string>{};
    }
    return it->second;
  };
}

// As Debian 12's stock /etc/hosts answers: ::1 first for localhost (getaddrinfo's order), and
// `node01`, a dual-stack cluster host.
inline HostResolver StockDebianHosts() {
  return HostTable({{"localhost", {"::1", "127.0.0.1"}},
                    {"ip6-localhost", {"::1"}},
                    {"node01", {"198.51.100.2", "2001:db8::2"}}});
}

}  // namespace ddq::testing
