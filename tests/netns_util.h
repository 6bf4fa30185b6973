// Networks of the tests' own (the one exception to "DDS stays on loopback"): Linux network
// namespaces joined by veth pairs, with addresses in TEST-NET-2 (198.51.100.0/24, never routed
// off this box), and a capture of what crosses them. Every namespace is deleted when its
// owner goes. Creating them needs root and iproute2; `made` is false where that fails, and the
// test skips.
#pragma once

#include <fcntl.h>
#include <linux/if_ether.h>
#include <linux/if_packet.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "proc_util.h"

namespace ddq::testing {

// `cmd` run inside namespace `ns` (ip netns exec execs: the pid is the command's).
inline std::vector<std::string> InNetns(const std::string& ns, std::vector<std::string> cmd) {
  cmd.insert(cmd.begin(), {"ip", "netns", "exec", ns});
  return cmd;
}

// What this machine lacks for network namespaces, or "" when it has it all: root, iproute2,
// and an `ip netns exec` that works (it needs a mount namespace: in some containers `ip netns
// add` succeeds and `exec` then fails with "mount --make-rslave /" failed). Probed once, with a
// namespace that is deleted at once.
inline const std::string& NetnsMissing() {
  static const std::string missing = [] {
    if (geteuid() != 0) return std::string("network namespaces need root");
    if (Sh("command -v ip >/dev/null 2>&1") != 0)
      return std::string("iproute2 ('ip') is not installed");
    const std::string ns = "ddqprobe" + std::to_string(getpid());
    const std::string log = FreshDir("netns", "probe") + "/log";
    if (Sh("ip netns add " + ns + " > " + log + " 2>&1") != 0)
      return "'ip netns add' fails here: " + ReadFile(log);
    const bool exec = Sh("ip netns exec " + ns + " true > " + log + " 2>&1") == 0;
    Sh("ip netns del " + ns + " 2>/dev/null");
    if (!exec) return "'ip netns exec' fails here (no mount namespace?): " + ReadFile(log);
    return std::string();
  }();
  return missing;
}

// A namespace with IPv6 off for every device made in it from now on (so the kernel's own
// neighbour discovery sends nothing) and loopback up. False when it cannot be made; a namespace
// made in part is deleted again.
inline bool AddNetns(const std::string& ns) {
  if (Sh("ip netns add " + ns + " 2>/dev/null") != 0) return false;
  if (Sh("ip netns exec " + ns +
         " sysctl -qw net.ipv6.conf.default.disable_ipv6=1 && "
         "ip -n " +
         ns + " link set lo up") == 0)
    return true;
  Sh("ip netns del " + ns + " 2>/dev/null");
  return false;
}

// Namespaces are named ddq<...><pid> (the test process's whole pid), so that tests/sweep.sh
// can delete those of a process that was killed before its destructors ran.
inline std::string NetnsTag() { return std::to_string(getpid()); }

// Waits (up to 5 s) until `dev` in `ns` has its carrier: a veth end reports none for a moment
// after it is set up, and a participant started then may miss the interface.
inline bool WaitUp(const std::string& ns, const std::string& dev) {
  for (int k = 0; k < 100; ++k) {
    if (Sh("ip -n " + ns + " link show " + dev + " | grep -q 'state UP'") == 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// Two namespaces joined by a veth pair, 198.51.100.1 in `a` and .2 in `b`.
struct VethPair {
  explicit VethPair(const std::string& letters) {
    const std::string tag = NetnsTag();
    a = "ddq" + letters.substr(0, 1) + tag, b = "ddq" + letters.substr(1, 1) + tag;
    va = "dq" + letters.substr(0, 1) + tag, vb = "dq" + letters.substr(1, 1) + tag;
    why = NetnsMissing();
    if (!why.empty()) return;
    made = AddNetns(a) && AddNetns(b);
    if (!made) why = "cannot create network namespaces " + a + " and " + b;
    set_up = made && Sh("ip -n " + a + " link add " + va + " type veth peer name " + vb +
                        " netns " + b) == 0;
    for (const auto& [ns, dev, ip] : {std::tuple{a, va, "198.51.100.1"}, {b, vb, "198.51.100.2"}})
      set_up = set_up && Sh("ip -n " + ns + " addr add " + ip + "/24 dev " + dev + " && ip -n " +
                            ns + " link set " + dev + " up") == 0;
    set_up = set_up && WaitUp(a, va) && WaitUp(b, vb);
  }
  // The namespaces go, and with them any /etc/netns/<namespace> folder (WriteHosts), whatever
  // the test's outcome.
  ~VethPair() {
    for (const std::string& ns : {a, b})
      Sh("ip netns del " + ns + " 2>/dev/null; rm -rf /etc/netns/" + ns);
  }
  // /etc/netns/<ns>/hosts, which `ip netns exec ns` shows its command as /etc/hosts.
  static void WriteHosts(const std::string& ns, const std::string& text) {
    std::filesystem::create_directories("/etc/netns/" + ns);
    std::ofstream("/etc/netns/" + ns + "/hosts") << text;
  }
  // The kernel's packet counter of `dev` in `ns` ("tx" or "rx").
  static uint64_t Packets(const std::string& ns, const std::string& dev, const char* dir) {
    return Counter(ns, dev, std::string(dir) + "_packets");
  }
  // The kernel's counter `name` of `dev` in `ns` ("tx_bytes", "rx_packets", ...).
  static uint64_t Counter(const std::string& ns, const std::string& dev, const std::string& name) {
    const std::string path = FreshDir("netns", "count") + "/n";
    Sh("ip netns exec " + ns + " cat /sys/class/net/" + dev + "/statistics/" + name + " > " + path);
    return std::stoull(ReadFile(path));
  }
  std::string a, b, va, vb;
  std::string why;  // when !made: what this machine lacks
  bool made = false, set_up = true;
};

// `hosts` namespaces on one Ethernet segment: host k has 198.51.100.(k+1)/24 on its eth0, and
// every eth0 is a port of a Linux bridge in a hub namespace of its own (where Capture listens).
struct Lan {
  Lan(const std::string& letter, int hosts) {
    const std::string tag = letter + NetnsTag();
    hub = "ddqhub" + tag;
    why = NetnsMissing();
    if (!why.empty()) return;
    made = AddNetns(hub);
    if (!made) {
      why = "cannot create network namespace " + hub;
      return;
    }
    set_up = Sh("ip -n " + hub + " link add br0 type bridge stp_state 0 && ip -n " + hub +
                " link set br0 up") == 0;
    for (int k = 0; k < hosts && set_up; ++k) {
      const std::string n = std::to_string(k), ns = "ddqh" + n + tag, port = "p" + n;
      names.push_back(ns);
      set_up = AddNetns(ns) &&
               Sh("ip -n " + hub + " link add " + port + " type veth peer name eth0 netns " + ns +
                  " && ip -n " + hub + " link set " + port + " master br0 && ip -n " + hub +
                  " link set " + port + " up && ip -n " + ns + " addr add " + Ip(k) +
                  "/24 dev eth0 && ip -n " + ns + " link set eth0 up") == 0;
    }
    for (int k = 0; k < int(names.size()) && set_up; ++k)
      set_up = WaitUp(names[size_t(k)], "eth0") &&
               WaitUp(hub, std::string("p").append(std::to_string(k)));
  }
  ~Lan() {
    for (const std::string& ns : names) Sh("ip netns del " + ns + " 2>/dev/null");
    if (made) Sh("ip netns del " + hub + " 2>/dev/null");
    for (const std::string& ns : names) Sh("rm -rf /etc/netns/" + ns);
  }
  const std::string& host(int k) const { return names.at(size_t(k)); }
  static std::string Ip(int k) {
    std::string ip = "198.51.100.";
    return ip.append(std::to_string(k + 1));
  }
  std::string hub;
  std::vector<std::string> names;
  std::string why;  // when !made: what this machine lacks
  bool made = false, set_up = false;
};

// Every UDP/IPv4 datagram that crosses the hub's bridge, from Start() to Stop(), with its
// payload kept per source address (up to `cap` bytes each). A raw packet socket is opened in
// the hub's namespace by a thread of its own that joins it (setns), so nothing else of the
// test process leaves its namespace.
class Capture {
 public:
  struct Source {
    uint64_t packets = 0, bytes = 0;
    std::string payload;  // the datagrams' payloads, one after another
  };

  explicit Capture(std::string ns, size_t cap = size_t(256) << 20)
      : ns_(std::move(ns)), cap_(cap) {}
  ~Capture() { Stop(); }

  // False (with `error()` saying why) when the socket cannot be opened in the namespace.
  bool Start() {
    std::atomic<int> state{0};  // 1 listening, -1 failed
    thread_ = std::thread([this, &state] {
      const int nsfd = open(("/var/run/netns/" + ns_).c_str(), O_RDONLY | O_CLOEXEC);
      if (nsfd < 0 || setns(nsfd, CLONE_NEWNET) != 0) {
        error_ = "cannot join network namespace " + ns_;
        state = -1;
        return;
      }
      close(nsfd);
      const int fd = socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
      if (fd < 0) {
        error_ = "cannot open a packet socket in " + ns_;
        state = -1;
        return;
      }
      const int buf = 32 << 20;
      setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &buf, sizeof buf);
      timeval tv{0, 100000};
      setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      state = 1;
      std::vector<unsigned char> frame(65536);
      while (!stop_) {
        sockaddr_ll from{};
        socklen_t len = sizeof from;
        const ssize_t n =
            recvfrom(fd, frame.data(), frame.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
        // A frame the bridge forwards is seen leaving one port after entering another: count
        // it once, as it enters.
        if (n <= 0 || from.sll_pkttype == PACKET_OUTGOING) continue;
        Add(frame.data(), size_t(n));
      }
      tpacket_stats st{};
      socklen_t st_len = sizeof st;
      if (getsockopt(fd, SOL_PACKET, PACKET_STATISTICS, &st, &st_len) == 0) dropped_ = st.tp_drops;
      close(fd);
    });
    while (state == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return state == 1;
  }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  const std::string& error() const { return error_; }
  // Frames the kernel dropped because the socket's buffer was full (after Stop()).
  uint64_t dropped() const { return dropped_; }
  // Per source IPv4 address; call after Stop().
  const std::map<std::string, Source>& sources() const { return sources_; }
  bool Contains(const std::string& ip, const std::string& marker) const {
    const auto it = sources_.find(ip);
    return it != sources_.end() && it->second.payload.find(marker) != std::string::npos;
  }

 private:
  void Add(const unsigned char* f, size_t n) {
    // Read byte by byte: the IPv4 header after a 14-byte Ethernet header is not aligned.
    constexpr size_t kEth = 14;
    if (n < kEth + 20 || f[12] != 0x08 || f[13] != 0x00) return;  // IPv4 only
    const unsigned char* ip = f + kEth;
    const size_t udp_at = kEth + size_t(ip[0] & 0x0f) * 4;
    if (ip[9] != IPPROTO_UDP || n < udp_at + 8) return;
    const std::string src = std::to_string(ip[12]) + "." + std::to_string(ip[13]) + "." +
                            std::to_string(ip[14]) + "." + std::to_string(ip[15]);
    Source& s = sources_[src];
    ++s.packets;
    const size_t payload = n - udp_at - 8;
    s.bytes += payload;
    if (s.payload.size() + payload <= cap_)
      s.payload.append(reinterpret_cast<const char*>(f + udp_at + 8), payload);
  }

  std::string ns_, error_;
  size_t cap_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::map<std::string, Source> sources_;  // written by the thread until Stop()
  uint64_t dropped_ = 0;
};

}  // namespace ddq::testing
