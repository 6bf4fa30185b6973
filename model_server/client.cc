#include "model_server/client.h"

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "core/io/files.h"
#include "core/io/sha256.h"
#include "core/policy/policy.h"

// After Eigen (via the policy headers): httplib includes <resolv.h>, whose `_res` macro
// breaks Eigen's headers, which use `_res` as a parameter name.
#include <httplib.h>

namespace ddq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

// The server's {"error"} text, or the start of whatever body it sent.
std::string ServerReason(const std::string& body) {
  try {
    const json j = json::parse(body);
    if (j.is_object() && j.contains("error")) return j["error"].get<std::string>();
  } catch (const json::exception&) {
  }
  return body.substr(0, 200);
}

// What went wrong when no response arrived, in words.
std::string ErrorText(httplib::Error e) {
  switch (e) {
    case httplib::Error::Connection:
      return "cannot connect (refused or unreachable)";
    case httplib::Error::ConnectionTimeout:
      return "timed out connecting";
    case httplib::Error::Read:
      return "the connection was lost while reading the reply";
    case httplib::Error::Write:
      return "the connection was lost while sending the request";
    case httplib::Error::Canceled:
      return "cancelled";
    case httplib::Error::SSLConnection:
      return "the TLS handshake failed (is it an https server?)";
    case httplib::Error::SSLLoadingCerts:
      return "cannot load the CA certificate";
    case httplib::Error::SSLServerVerification:
      return "the server's certificate did not verify (pass its CA with --ca-cert)";
    default:
      return httplib::to_string(e);
  }
}

std::string Unquote(const std::string& etag) {
  if (etag.size() >= 2 && etag.front() == '"' && etag.back() == '"')
    return etag.substr(1, etag.size() - 2);
  return etag;
}

}  // namespace

ServerUrl ParseServerUrl(const std::string& url) {
  ServerUrl u;
  std::string rest;
  if (url.rfind("http://", 0) == 0) {
    u.scheme = "http";
    rest = url.substr(7);
  } else if (url.rfind("https://", 0) == 0) {
    u.scheme = "https";
    rest = url.substr(8);
  } else {
    throw std::invalid_argument("not a server URL (want http://HOST:PORT or https://HOST:PORT): '" +
                                url + "'");
  }
  if (!rest.empty() && rest.back() == '/') rest.pop_back();
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0 || rest.find('/') != std::string::npos)
    throw std::invalid_argument("server URL '" + url + "' needs HOST:PORT and no path");
  u.host = rest.substr(0, colon);
  const std::string port = rest.substr(colon + 1);
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) < 1 ||
      std::stoi(port) > 65535)
    throw std::invalid_argument("server URL '" + url + "' has a bad port '" + port + "'");
  u.port = std::stoi(port);
  return u;
}

std::pair<std::string, std::string> SplitSnapshotUrl(const std::string& url) {
  const size_t scheme_end = url.find("://");
  const size_t path =
      scheme_end == std::string::npos ? std::string::npos : url.find('/', scheme_end + 3);
  if (path == std::string::npos || url.substr(path) == "/")
    return {ParseServerUrl(url).Text(), "latest"};
  const std::string server = ParseServerUrl(url.substr(0, path)).Text();
  constexpr std::string_view kPrefix = "/v1/snapshots/";
  const std::string p = url.substr(path);
  if (p.compare(0, kPrefix.size(), kPrefix) != 0 || p.size() == kPrefix.size() ||
      p.find('/', kPrefix.size()) != std::string::npos)
    throw std::invalid_argument("snapshot URL '" + url +
                                "' should be SERVER or SERVER/v1/snapshots/ID");
  return {server, p.substr(kPrefix.size())};
}

struct ModelClient::Impl {
  ServerUrl server;
  ClientOptions o;
  std::unique_ptr<httplib::Client> http;

  Impl(const std::string& url, ClientOptions opts)
      : server(ParseServerUrl(url)), o(std::move(opts)) {
    http = std::make_unique<httplib::Client>(server.Text());
    const auto t = std::chrono::duration<double>(o.timeout_seconds);
    http->set_connection_timeout(std::chrono::duration_cast<std::chrono::microseconds>(t));
    http->set_read_timeout(std::chrono::duration_cast<std::chrono::microseconds>(t));
    http->set_write_timeout(std::chrono::duration_cast<std::chrono::microseconds>(t));
    http->set_keep_alive(true);
    http->set_tcp_nodelay(true);  // see model_server/server.cc
    if (server.scheme == "https") {
      if (!o.ca_cert_file.empty()) http->set_ca_cert_path(o.ca_cert_file.c_str());
      http->enable_server_certificate_verification(true);
    }
  }

  httplib::Headers Headers() const {
    httplib::Headers h;
    if (!o.token.empty()) h.emplace("Authorization", "Bearer " + o.token);
    return h;
  }

  [[noreturn]] void Fail(const std::string& what, const httplib::Result& r) const {
    if (!r) {
      throw ModelServerError(server.Text() + ": " + what + ": " + ErrorText(r.error()), 0);
    }
    throw ModelServerError(server.Text() + ": " + what + ": HTTP " + std::to_string(r->status) +
                               ": " + ServerReason(r->body),
                           r->status);
  }

  json GetJson(const std::string& path, const std::string& what) {
    const httplib::Result r = http->Get(path, Headers());
    if (!r || r->status != 200) Fail(what, r);
    try {
      return json::parse(r->body);
    } catch (const json::exception& e) {
      throw ModelServerError(server.Text() + ": " + what + ": not JSON: " + e.what(), r->status);
    }
  }
};

ModelClient::ModelClient(const std::string& server_url, ClientOptions options)
    : impl_(std::make_unique<Impl>(server_url, std::move(options))) {
  url_ = impl_->server.Text();
}

ModelClient::~ModelClient() = default;

json ModelClient::Push(const std::string& bytes, bool pin) {
  const std::string path = pin ? "/v1/snapshots?pin=1" : "/v1/snapshots";
  const httplib::Result r =
      impl_->http->Post(path, impl_->Headers(), bytes, "application/octet-stream");
  if (!r || (r->status != 200 && r->status != 201)) impl_->Fail("push", r);
  return json::parse(r->body);
}

json ModelClient::Meta(const std::string& id) {
  return impl_->GetJson("/v1/snapshots/" + id + "/meta", "snapshot " + id);
}

json ModelClient::List(size_t offset, size_t limit) {
  return impl_->GetJson(
      "/v1/snapshots?offset=" + std::to_string(offset) + "&limit=" + std::to_string(limit),
      "listing");
}

std::string ModelClient::Fetch(const std::string& id) {
  const httplib::Result r = impl_->http->Get("/v1/snapshots/" + id, impl_->Headers());
  if (!r || r->status != 200) impl_->Fail("snapshot " + id, r);
  const std::string want = Unquote(r->get_header_value("ETag"));
  const std::string got = ToHex(Sha256(r->body));
  if (want != got)
    throw ModelServerError(url_ + ": snapshot " + id + ": checksum mismatch: the server says " +
                               want + ", the body hashes to " + got,
                           r->status);
  return r->body;
}

ModelClient::PullResult ModelClient::Pull(const std::string& id, const std::string& out,
                                          const PullOptions& opt) {
  auto log = [&](const std::string& line) {
    if (opt.log) opt.log(line);
  };
  PullResult result;
  // Pin the snapshot first, so "latest" moving on mid-download cannot splice two files.
  result.meta = Meta(id);
  std::string sha, sid;
  uint64_t size = 0;
  try {
    sha = result.meta.at("sha256").get<std::string>();
    size = result.meta.at("size").get<uint64_t>();
    sid = std::to_string(result.meta.at("id").get<uint64_t>());
  } catch (const json::exception& e) {
    throw ModelServerError(
        url_ + ": snapshot " + id +
            ": the server's entry has no usable id, sha256 and size: " + e.what(),
        200);
  }

  std::error_code ec;
  if (fs::is_regular_file(out, ec)) {
    try {
      if (ToHex(Sha256(ReadFileBounded(out, size + 1))) == sha) {
        result.unchanged = true;
        result.bytes = size;
        return result;
      }
    } catch (const SnapshotError&) {
      // Something else is there: it is replaced once the download verifies.
    }
  }

  // "<out>.part" holds the bytes so far; "<out>.part.sha256" names the snapshot they belong to.
  const std::string part = out + ".part", part_meta = out + ".part.sha256";
  uint64_t have = 0;
  if (fs::exists(part, ec)) {
    std::string owner;
    try {
      owner = ReadFileBounded(part_meta, 128);
    } catch (const SnapshotError&) {
    }
    if (owner == sha + "\n" && fs::file_size(part, ec) <= size) {
      have = fs::file_size(part, ec);
      if (have > 0) {
        result.resumed_at = have;
        ++result.resumes;
        log("resuming " + part + " at byte " + std::to_string(have));
      }
    } else {
      fs::remove(part, ec);
    }
  }
  WriteFileAtomic(part_meta, {sha + "\n"});
  const int fd = ::open(part.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw SnapshotError(part, "cannot open: " + ErrnoText(errno));
  struct Closer {
    int fd;
    ~Closer() {
      if (fd >= 0) ::close(fd);
    }
  } closer{fd};
  if (::ftruncate(fd, off_t(have)) != 0)
    throw SnapshotError(part, "cannot truncate: " + ErrnoText(errno));

  auto discard = [&](const std::string& why, int status) {
    ::close(closer.fd);
    closer.fd = -1;
    fs::remove(part, ec);
    fs::remove(part_meta, ec);
    throw ModelServerError(url_ + ": snapshot " + id + ": " + why, status);
  };

  Clock::time_point lost_since{};
  const auto started = Clock::now();
  uint64_t received_total = 0;
  while (have < size) {
    httplib::Headers headers = impl_->Headers();
    if (have > 0) headers.emplace("Range", "bytes=" + std::to_string(have) + "-");
    // Bytes this reply brought (`have` can fall, when a server that ignores Range starts over).
    const uint64_t received_before = received_total;
    int status = 0;
    // The response handler sorts the reply before its body arrives. Only a 200 or 206 of this
    // snapshot is written to the part; an error's body is kept as the reason. Whatever the
    // handler refuses is cancelled, which httplib reports as no response at all, so the reason
    // is kept here, not looked for in the (absent) result.
    bool taking = false;
    std::string refused, write_error, error_body;
    const httplib::Result r = impl_->http->Get(
        "/v1/snapshots/" + sid, headers,
        [&](const httplib::Response& res) {
          status = res.status;
          if (res.status != 200 && res.status != 206) return true;
          const std::string etag = Unquote(res.get_header_value("ETag"));
          if (etag.empty()) {
            refused = "the reply has no ETag, so its bytes cannot be matched to sha256 " + sha;
            return false;
          }
          if (etag != sha) {
            refused = "the server's copy changed during the download (its ETag is now " + etag +
                      ", the snapshot's sha256 " + sha + ")";
            return false;
          }
          if (res.status == 200 && have > 0) {
            // A server (or proxy) that ignores Range sends the whole file: start over, or the
            // part would hold its start twice.
            log("the server ignored the Range and sent the whole snapshot; starting over");
            if (::ftruncate(fd, 0) != 0) {
              write_error = "cannot truncate " + part + ": " + ErrnoText(errno);
              return false;
            }
            have = 0;
            result.resumed_at = 0;
          }
          taking = true;
          return true;
        },
        [&](const char* data, size_t n) {
          if (!taking) {
            if (error_body.size() < 4096)
              error_body.append(data, std::min(n, 4096 - error_body.size()));
            return true;
          }
          if (have + n > size) {
            write_error =
                "the server sent more than the snapshot's " + std::to_string(size) + " bytes";
            return false;
          }
          size_t done = 0;
          while (done < n) {
            const ssize_t w = ::write(fd, data + done, n - done);
            if (w < 0 && errno == EINTR) continue;
            if (w < 0) {
              write_error = "cannot write " + part + ": " + ErrnoText(errno);
              return false;
            }
            done += size_t(w);
          }
          have += n;
          received_total += n;
          if (opt.max_bytes_per_second > 0) {
            const auto due =
                started + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                              double(received_total) / opt.max_bytes_per_second));
            std::this_thread::sleep_until(due);
          }
          return true;
        });
    if (!write_error.empty()) discard(write_error, status);
    if (!refused.empty()) discard(refused, status);
    if (r && taking && have == size) break;
    if (r && !taking) {
      const std::string reason = "HTTP " + std::to_string(status) + ": " + ServerReason(error_body);
      if (status == 404) discard("gone from the server (dropped by retention?): " + reason, 404);
      if (status == 416)
        discard("the server cannot resume at byte " + std::to_string(have) + ": " + reason, 416);
      // A refusal (401, 403, ...): the part may still be right, so it is kept.
      if (status < 500)
        throw ModelServerError(url_ + ": snapshot " + id + ": " + reason + "; " +
                                   std::to_string(have) + " of " + std::to_string(size) +
                                   " bytes are kept in " + part + " for the next pull",
                               status);
    }
    // A lost connection, a short reply or a 5xx: retry, then resume. The clock runs from the
    // last reply that brought bytes, so a long download survives more than one loss.
    if (lost_since == Clock::time_point{} || received_total > received_before)
      lost_since = Clock::now();
    const double lost = std::chrono::duration<double>(Clock::now() - lost_since).count();
    if (lost >= opt.retry_seconds)
      throw ModelServerError(url_ + ": snapshot " + id + ": no connection for " +
                                 std::to_string(int(opt.retry_seconds)) + " s; " +
                                 std::to_string(have) + " of " + std::to_string(size) +
                                 " bytes are kept in " + part + " for the next pull",
                             0);
    log(std::string("connection lost (") +
        (r ? "HTTP " + std::to_string(status) : ErrorText(r.error())) + ") at byte " +
        std::to_string(have) + " of " + std::to_string(size) + "; retrying");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    impl_ = std::make_unique<Impl>(url_, impl_->o);  // a fresh connection
    if (have > 0) {
      result.resumed_at = have;
      ++result.resumes;
      log("resuming at byte " + std::to_string(have));
    }
  }
  if (::fsync(fd) != 0) throw SnapshotError(part, "cannot fsync: " + ErrnoText(errno));
  ::close(closer.fd);
  closer.fd = -1;

  const std::string bytes = ReadFileBounded(part, size + 1);
  const std::string got = ToHex(Sha256(bytes));
  if (got != sha)
    discard("checksum mismatch: the server says " + sha + ", the download hashes to " + got, 0);
  try {
    ParsePolicy(bytes, url_ + "/v1/snapshots/" + sid);
  } catch (const std::exception& e) {
    discard(std::string("not a usable snapshot: ") + e.what(), 0);
  }
  if (::rename(part.c_str(), out.c_str()) != 0)
    throw SnapshotError(out, "cannot rename '" + part + "' into place: " + ErrnoText(errno));
  fs::remove(part_meta, ec);
  WriteFileAtomic(out + ".sha256", {sha + "  " + fs::path(out).filename().string() + "\n"});
  result.bytes = size;
  return result;
}

}  // namespace ddq
