// Socket options for an httplib server that must own its port alone.
#pragma once

#include <httplib.h>

namespace ddq {

// httplib's default options add SO_REUSEPORT to SO_REUSEADDR; with it a second process can bind
// the same fixed port on Linux and silently take half the connections. This keeps only
// SO_REUSEADDR (a restart may rebind a port in TIME_WAIT at once).
inline void BindExclusively(httplib::Server& server) {
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
}

}  // namespace ddq
