// The model server as real processes on loopback (docs/MODEL_SERVER.md): `ddq serve`, `ddq push`
// and `ddq pull`, and raw HTTP against them: listing, latest/best, ETag and 304, Range, the
// checksum; bad requests, each with its 4xx while the server keeps serving; the token; kill -9
// mid-download (the pull resumes) and mid-publish (the index survives); retention under a stream
// of publishes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/config/run_config.h"
#include "core/io/sha256.h"
#include "core/policy/policy.h"
#include "core/policy/q_policy.h"
#include "model_server/test_snapshots.h"
#include "proc_util.h"

// After the project headers (see model_server/server.cc).
#include <httplib.h>

namespace ddq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::DdqBinary;
using testing::MakeSnapshot;
using testing::Proc;

std::string TempDir(const std::string& name) { return testing::FreshDir("ms", name); }

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// One `ddq serve` child on 127.0.0.1.
class Server {
 public:
  Server(std::string dir, std::vector<std::string> extra = {})
      : dir_(std::move(dir)), extra_(std::move(extra)) {}
  ~Server() {
    if (proc_ && proc_->running()) {
      proc_->Signal(SIGKILL);
      proc_->Wait(10);
    }
  }

  // Starts it (on `port`, or any free port the first time) and waits until it listens.
  void Start(int port = 0) {
    const std::string address = dir_ + "/address.json";
    fs::remove(address);
    std::vector<std::string> cmd = {DdqBinary(),      "serve",
                                    "--store",        dir_ + "/store",
                                    "--listen",       "127.0.0.1:" + std::to_string(port),
                                    "--address-file", address};
    cmd.insert(cmd.end(), extra_.begin(), extra_.end());
    proc_ = std::make_unique<Proc>(cmd, dir_ + "/serve.out",
                                   dir_ + "/serve." + std::to_string(starts_++) + ".err");
    for (int k = 0; k < 400 && !fs::exists(address); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    ASSERT_TRUE(fs::exists(address)) << proc_->err();
    url_ = json::parse(testing::ReadFile(address))["url"].get<std::string>();
    port_ = std::stoi(url_.substr(url_.rfind(':') + 1));
  }
  void Kill9() {
    proc_->Signal(SIGKILL);
    ASSERT_TRUE(proc_->Wait(10));
  }
  // SIGTERM: it should exit 143 (128 + SIGTERM: stopped by a signal) promptly.
  int Terminate() {
    proc_->Signal(SIGTERM);
    EXPECT_TRUE(proc_->Wait(20));
    return proc_->exit_code();
  }
  bool running() { return proc_->running(); }

  const std::string& url() const { return url_; }
  int port() const { return port_; }
  httplib::Client Client() const {
    httplib::Client c(url_);
    c.set_read_timeout(10, 0);
    return c;
  }

 private:
  std::string dir_;
  std::vector<std::string> extra_;
  std::unique_ptr<Proc> proc_;
  std::string url_;
  int port_ = 0;
  int starts_ = 0;
};

httplib::Result Push(httplib::Client& c, const std::string& bytes, const std::string& query = "",
                     const std::string& token = "") {
  httplib::Headers h;
  if (!token.empty()) h.emplace("Authorization", "Bearer " + token);
  return c.Post("/v1/snapshots" + query, h, bytes, "application/octet-stream");
}

// A valid policy snapshot of about 34 MB (three hidden layers of 2048): more than loopback's
// socket buffers hold, so a server killed mid-download really cuts the transfer short.
std::string MakeBigSnapshot() {
  const DdqConfig cfg = LoadConfig("", {"learner.q_hidden=2048", "learner.q_layers=3"});
  Rng rng(7);
  return PolicySnapshotBytes(cfg, nn::Mlp(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng),
                             99);
}

std::string Unquote(const std::string& s) { return s.size() >= 2 ? s.substr(1, s.size() - 2) : s; }

TEST(ModelServer, ServesListingLatestBestEtagRangeAndChecksum) {
  const std::string d = TempDir("serve");
  Server server(d);
  ASSERT_NO_FATAL_FAILURE(server.Start());
  auto c = server.Client();
  const std::string a = MakeSnapshot(10, 0.6), b = MakeSnapshot(20, 0.9), l = MakeSnapshot(30, 0.7);
  for (const std::string* s : {&a, &b, &l}) {
    auto r = Push(c, *s);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 201) << r->body;
  }
  auto again = Push(c, b);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200);  // already stored
  EXPECT_FALSE(json::parse(again->body)["added"].get<bool>());

  // The listing: newest first, paged, with every field a user needs.
  auto r = c.Get("/v1/snapshots?limit=2");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json page = json::parse(r->body);
  EXPECT_EQ(page["total"], 3);
  ASSERT_EQ(page["snapshots"].size(), 2u);
  EXPECT_EQ(page["next_offset"], 2);
  const json& newest = page["snapshots"][0];
  EXPECT_EQ(newest["id"], 3);
  EXPECT_EQ(newest["version"], 30);
  EXPECT_EQ(newest["episode"], 300);
  EXPECT_EQ(newest["run_id"], "run-a");
  EXPECT_EQ(newest["size"], l.size());
  EXPECT_EQ(newest["sha256"], ToHex(Sha256(l)));
  EXPECT_DOUBLE_EQ(newest["eval"]["achievement_rate"].get<double>(), 0.7);
  for (const char* k : {"created_unix_ms", "config_sha256", "algorithm", "pinned"})
    EXPECT_TRUE(newest.contains(k)) << k;
  r = c.Get("/v1/snapshots?offset=2&limit=2");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["snapshots"][0]["id"], 1);

  // latest, best and a store id: the exact bytes, ETag = their SHA-256, Content-Length.
  for (const auto& [id, want] : std::vector<std::pair<std::string, const std::string*>>{
           {"latest", &l}, {"best", &b}, {"1", &a}}) {
    r = c.Get("/v1/snapshots/" + id);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << id;
    EXPECT_EQ(r->body, *want) << id;
    EXPECT_EQ(Unquote(r->get_header_value("ETag")), ToHex(Sha256(*want))) << id;
    EXPECT_EQ(r->get_header_value("Content-Length"), std::to_string(want->size())) << id;
  }
  // By content address too.
  r = c.Get("/v1/snapshots/" + ToHex(Sha256(a)));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, a);

  // If-None-Match with the current tag: 304 and no body; with another: the body.
  const std::string etag = "\"" + ToHex(Sha256(b)) + "\"";
  r = c.Get("/v1/snapshots/best", {{"If-None-Match", etag}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 304);
  EXPECT_TRUE(r->body.empty());
  r = c.Get("/v1/snapshots/best", {{"If-None-Match", "\"" + std::string(64, '0') + "\""}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);

  // Range: a middle slice, an open-ended tail, a suffix.
  r = c.Get("/v1/snapshots/1", {{"Range", "bytes=100-199"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 206);
  EXPECT_EQ(r->body, a.substr(100, 100));
  EXPECT_EQ(r->get_header_value("Content-Range"), "bytes 100-199/" + std::to_string(a.size()));
  r = c.Get("/v1/snapshots/1", {{"Range", "bytes=" + std::to_string(a.size() - 10) + "-"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 206);
  EXPECT_EQ(r->body, a.substr(a.size() - 10));
  r = c.Get("/v1/snapshots/1", {{"Range", "bytes=-7"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, a.substr(a.size() - 7));

  // The ONNX export of a stored snapshot.
  r = c.Get("/v1/snapshots/best/onnx");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_GT(r->body.size(), 10000u);
  EXPECT_EQ(Unquote(r->get_header_value("ETag")), ToHex(Sha256(r->body)));

  // `ddq pull` verifies and writes a sha256sum file beside the snapshot.
  Proc pull({DdqBinary(), "pull", "--server", server.url(), "--id", "best", "--out", d + "/b.ddq",
             "--json"},
            d + "/p.out", d + "/p.err");
  ASSERT_TRUE(pull.Wait(60));
  ASSERT_EQ(pull.exit_code(), 0) << pull.err();
  EXPECT_EQ(testing::ReadFile(d + "/b.ddq"), b);
  EXPECT_EQ(testing::Sh("cd " + d + " && sha256sum --quiet -c b.ddq.sha256"), 0);
  EXPECT_FALSE(fs::exists(d + "/b.ddq.part"));

  // /metrics: Prometheus text with requests by route and status, a histogram, the store size.
  r = c.Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_NE(
      r->body.find("ddq_model_server_requests_total{route=\"/v1/snapshots/{id}\",code=\"206\"}"),
      std::string::npos)
      << r->body;
  EXPECT_NE(r->body.find("ddq_model_server_request_duration_seconds_bucket{le=\"+Inf\"}"),
            std::string::npos);
  EXPECT_NE(r->body.find("ddq_model_server_snapshots 3"), std::string::npos);
  EXPECT_NE(r->body.find("ddq_model_server_pushes_total{outcome=\"existing\"} 1"),
            std::string::npos);

  EXPECT_EQ(server.Terminate(), 143);
  fs::remove_all(d);
}

TEST(ModelServer, RefusesBadRequestsWithTheRight4xxAndKeepsServing) {
  const std::string d = TempDir("bad");
  Server server(d);
  ASSERT_NO_FATAL_FAILURE(server.Start());
  auto c = server.Client();
  ASSERT_EQ(Push(c, MakeSnapshot(1, 0.5))->status, 201);
  // A fresh connection each time: the server may close one after refusing a request.
  auto expect_status = [&](const std::string& path, int status, httplib::Headers h = {}) {
    auto c = server.Client();
    auto r = c.Get(path, h);
    ASSERT_TRUE(r) << path << " (want " << status << "): " << httplib::to_string(r.error());
    EXPECT_EQ(r->status, status) << path << " -> " << r->body;
    if (r->status >= 400) {
      EXPECT_NE(r->body.find("\"error\""), std::string::npos) << path;
    }
    auto ok = c.Get("/healthz");
    ASSERT_TRUE(ok) << "the server stopped answering after " << path;
    EXPECT_EQ(ok->status, 200);
  };
  // Traversal, encoded dots, NUL, overlong and malformed ids: 400 before any file is touched.
  for (const char* p :
       {"/v1/snapshots/..", "/v1/snapshots/%2e%2e", "/v1/snapshots/%2E%2E%2Findex.json",
        "/v1/snapshots/..%2F..%2Fetc%2Fpasswd", "/v1/snapshots/a%00b", "/v1/snapshots/1%00",
        "/v1/snapshots/012", "/v1/snapshots/-1", "/v1/snapshots/index.json",
        "/v1/snapshots/12345678901234567890123", "/v1/snapshots/%2e%2e/onnx",
        "/v1/snapshots/..%2fstore/meta"})
    expect_status(p, 400);
  expect_status("/v1/snapshots/" + std::string(5000, 'a'), 400);
  expect_status("/v1/snapshots/" + std::string(64, 'a'), 404);  // well-formed, unknown
  expect_status("/v1/snapshots/99", 404);
  expect_status("/v1/nothing", 404);
  expect_status("/v1/snapshots?limit=0", 400);
  expect_status("/v1/snapshots?limit=abc", 400);
  expect_status("/v1/snapshots?colour=red", 400);
  // Malformed or unsatisfiable Range: 416.
  for (const char* range : {"bytes=abc", "bytes=5-2", "items=0-1", "bytes=99999999-"})
    expect_status("/v1/snapshots/1", 416, {{"Range", range}});
  // Oversized headers: one line over httplib's limit (400), or many adding up (431).
  expect_status("/healthz", 400, {{"X-Big", std::string(20000, 'x')}});
  httplib::Headers many;
  for (int k = 0; k < 40; ++k) many.emplace("X-H" + std::to_string(k), std::string(500, 'y'));
  expect_status("/v1/snapshots/1", 431, many);
  // Pushes of what is not a policy snapshot: 422 with the reason, nothing stored.
  std::string corrupted = MakeSnapshot(2, 0.5);
  corrupted[corrupted.size() / 2] ^= 1;
  const std::string& corrupt = corrupted;
  const std::string garbage = "hello";
  for (const std::string* bad : {&corrupt, &garbage}) {
    auto r = Push(c, *bad);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
  }
  auto r = Push(c, "");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = Push(c, MakeSnapshot(3, 0.5), "?pin=maybe");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = c.Get("/v1/snapshots");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["total"], 1);
  // What is on disk is only the store's own.
  std::vector<std::string> names;
  for (const auto& f : fs::directory_iterator(d + "/store")) names.push_back(f.path().filename());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"blobs", "index.json"}));
  fs::remove_all(d);
}

TEST(ModelServer, TheTokenGuardsEveryRouteButHealthz) {
  const std::string d = TempDir("token");
  WriteBytes(d + "/read.token", "reader-secret\n");
  WriteBytes(d + "/push.token", "pusher-secret\n");
  fs::permissions(d + "/read.token", fs::perms::owner_read | fs::perms::owner_write);
  fs::permissions(d + "/push.token", fs::perms::owner_read | fs::perms::owner_write);
  Server server(d, {"--token-file", d + "/read.token", "--push-token-file", d + "/push.token"});
  ASSERT_NO_FATAL_FAILURE(server.Start());
  auto c = server.Client();
  auto r = c.Get("/healthz");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  for (const char* p :
       {"/v1/snapshots", "/v1/snapshots/latest", "/metrics", "/v1/snapshots/1/onnx"}) {
    r = c.Get(p);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401) << p;
    EXPECT_EQ(r->get_header_value("WWW-Authenticate"), "Bearer");
    r = c.Get(p, {{"Authorization", "Bearer reader-secreT"}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401) << p;
    r = c.Get(p, {{"Authorization", "Basic cmVhZGVyLXNlY3JldA=="}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401) << p;
  }
  // Pushing needs the push token; the read token is not enough.
  const std::string snap = MakeSnapshot(1, 0.5);
  r = Push(c, snap, "", "reader-secret");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = Push(c, snap, "", "pusher-secret");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201) << r->body;
  r = c.Get("/v1/snapshots/latest", {{"Authorization", "Bearer reader-secret"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, snap);
  // `ddq pull` with the token file; without it, a clear refusal and no file.
  Proc ok({DdqBinary(), "pull", "--server", server.url(), "--out", d + "/s.ddq", "--token-file",
           d + "/read.token"},
          d + "/ok.out", d + "/ok.err");
  ASSERT_TRUE(ok.Wait(60));
  EXPECT_EQ(ok.exit_code(), 0) << ok.err();
  Proc no({DdqBinary(), "pull", "--server", server.url(), "--out", d + "/n.ddq"}, d + "/no.out",
          d + "/no.err");
  ASSERT_TRUE(no.Wait(60));
  EXPECT_EQ(no.exit_code(), 1);
  EXPECT_NE(no.err().find("HTTP 401"), std::string::npos) << no.err();
  EXPECT_FALSE(fs::exists(d + "/n.ddq"));
  fs::remove_all(d);
}

TEST(ModelServer, RefusesAPushOverTheBodyLimitWith413) {
  const std::string d = TempDir("limit");
  Server server(d, {"--max-snapshot-bytes", "50000"});
  ASSERT_NO_FATAL_FAILURE(server.Start());
  auto c = server.Client();
  auto r = Push(c, MakeSnapshot(1, 0.5));  // about 90 KB
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
  auto health = server.Client().Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(json::parse(health->body)["snapshots"], 0);
  fs::remove_all(d);
}

// HTTPS with the model server's identity from `ddq pki init` (issued by its CA, names
// 127.0.0.1): `ddq push` and `ddq pull` trust the CA they are given, and refuse a server they
// cannot verify.
TEST(ModelServer, ServesHttpsWithAGivenCertificate) {
  const std::string d = TempDir("tls");
  Proc pki({DdqBinary(), "pki", "init", d + "/pki"}, d + "/pki.out", d + "/pki.err");
  ASSERT_TRUE(pki.Wait(60));
  ASSERT_EQ(pki.exit_code(), 0) << pki.err();
  const std::string ca = d + "/pki/ca.cert.pem";
  Server server(d, {"--tls-cert", d + "/pki/model-server.cert.pem", "--tls-key",
                    d + "/pki/model-server.key.pem"});
  ASSERT_NO_FATAL_FAILURE(server.Start());
  ASSERT_EQ(server.url().rfind("https://", 0), 0u) << server.url();
  const std::string snap = MakeSnapshot(3, 0.5);
  WriteBytes(d + "/s.ddq", snap);
  Proc push(
      {DdqBinary(), "push", "--server", server.url(), "--snapshot", d + "/s.ddq", "--ca-cert", ca},
      d + "/push.out", d + "/push.err");
  ASSERT_TRUE(push.Wait(60));
  ASSERT_EQ(push.exit_code(), 0) << push.err();
  Proc pull(
      {DdqBinary(), "pull", "--server", server.url(), "--out", d + "/got.ddq", "--ca-cert", ca},
      d + "/pull.out", d + "/pull.err");
  ASSERT_TRUE(pull.Wait(60));
  ASSERT_EQ(pull.exit_code(), 0) << pull.err();
  EXPECT_TRUE(testing::ReadFile(d + "/got.ddq") == snap);
  // Without the CA the certificate does not verify; over plain HTTP the server does not answer.
  Proc untrusted({DdqBinary(), "pull", "--server", server.url(), "--out", d + "/u.ddq",
                  "--retry-seconds", "0"},
                 d + "/u.out", d + "/u.err");
  ASSERT_TRUE(untrusted.Wait(60));
  EXPECT_EQ(untrusted.exit_code(), 1);
  EXPECT_FALSE(fs::exists(d + "/u.ddq"));
  httplib::Client plain("http://127.0.0.1:" + std::to_string(server.port()));
  plain.set_read_timeout(5, 0);
  auto r = plain.Get("/healthz");
  EXPECT_TRUE(!r || r->status >= 400);
  fs::remove_all(d);
}

TEST(ModelServer, PullResumesAfterTheServerIsKilledMidDownload) {
  const std::string d = TempDir("resume");
  Server server(d);
  ASSERT_NO_FATAL_FAILURE(server.Start());
  auto c = server.Client();
  const std::string snap = MakeBigSnapshot();
  ASSERT_GT(snap.size(), 30u << 20);
  ASSERT_EQ(Push(c, snap)->status, 201);
  // At 4 MB/s the download takes about 8 s; the kill lands after the first 4 MB.
  constexpr uint64_t kKillAfter = 4u << 20;
  Proc pull({DdqBinary(), "pull", "--server", server.url(), "--id", "latest", "--out",
             d + "/got.ddq", "--limit-rate", "4000000", "--json"},
            d + "/p.out", d + "/p.err");
  const std::string part = d + "/got.ddq.part";
  for (int k = 0; k < 500 && (!fs::exists(part) || fs::file_size(part) < kKillAfter); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(part)) << pull.err();
  ASSERT_NO_FATAL_FAILURE(server.Kill9());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_FALSE(fs::exists(d + "/got.ddq"));  // nothing under the name until it verifies
  const uint64_t held = fs::file_size(part);
  EXPECT_LT(held, snap.size()) << "the download finished before the kill: make it slower";
  ASSERT_NO_FATAL_FAILURE(server.Start(server.port()));  // the same store, the same port
  ASSERT_TRUE(pull.Wait(120));
  ASSERT_EQ(pull.exit_code(), 0) << pull.err();
  const json j = json::parse(pull.out());
  EXPECT_GE(j["resumes"].get<int>(), 1) << pull.err();
  EXPECT_GE(j["resumed_at"].get<uint64_t>(), kKillAfter) << pull.err();
  EXPECT_LT(j["resumed_at"].get<uint64_t>(), snap.size());
  EXPECT_NE(pull.err().find("resuming at byte"), std::string::npos) << pull.err();
  EXPECT_TRUE(testing::ReadFile(d + "/got.ddq") == snap);
  EXPECT_FALSE(fs::exists(part));
  EXPECT_FALSE(fs::exists(part + ".sha256"));
  fs::remove_all(d);
}

// Retention drops a snapshot while it is being downloaded: the download completes and verifies,
// and the file goes only when it has ended.
TEST(ModelServer, ASnapshotIsNotDeletedWhileItIsBeingDownloaded) {
  const std::string d = TempDir("lease");
  Server server(d, {"--keep-last", "1", "--no-keep-best"});
  ASSERT_NO_FATAL_FAILURE(server.Start());
  auto c = server.Client();
  const std::string big = MakeBigSnapshot();
  ASSERT_EQ(Push(c, big)->status, 201);
  const std::string blob = d + "/store/blobs/" + ToHex(Sha256(big)) + ".ddq";
  Proc pull({DdqBinary(), "pull", "--server", server.url(), "--id", "1", "--out", d + "/got.ddq",
             "--limit-rate", "8000000"},
            d + "/p.out", d + "/p.err");
  const std::string part = d + "/got.ddq.part";
  for (int k = 0; k < 500 && (!fs::exists(part) || fs::file_size(part) < (2u << 20)); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(part)) << pull.err();
  ASSERT_EQ(Push(c, MakeSnapshot(2, 0.5))->status, 201);  // keep-last 1: snapshot 1 is dropped
  auto r = c.Get("/v1/snapshots");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["total"], 1);
  EXPECT_TRUE(fs::exists(blob)) << "deleted mid-download";
  r = c.Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_NE(r->body.find("ddq_model_server_pending_deletes 1"), std::string::npos);
  ASSERT_TRUE(pull.Wait(60));
  ASSERT_EQ(pull.exit_code(), 0) << pull.err();
  EXPECT_TRUE(testing::ReadFile(d + "/got.ddq") == big);
  for (int k = 0; k < 100 && fs::exists(blob); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(fs::exists(blob)) << "kept after the download ended";
  fs::remove_all(d);
}

// A server that lies about the snapshot: the pull must fail, naming the mismatch, and leave no
// file under the name (nor a .part that cannot be right).
TEST(ModelServer, PullRefusesAChecksumMismatchAndLeavesNoFile) {
  const std::string d = TempDir("mismatch");
  const std::string snap = MakeSnapshot(5, 0.5);
  std::string tampered = snap;
  tampered[tampered.size() - 40] ^= 0x20;
  const std::string claimed = ToHex(Sha256(snap));
  httplib::Server fake;
  fake.Get(R"(/v1/snapshots/([^/]+)/meta)", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content(
        json({{"id", 1}, {"sha256", claimed}, {"size", snap.size()}, {"version", 5}}).dump(),
        "application/json");
  });
  fake.Get(R"(/v1/snapshots/([^/]+))", [&](const httplib::Request&, httplib::Response& res) {
    res.set_header("ETag", "\"" + claimed + "\"");
    res.set_content(tampered, "application/octet-stream");
  });
  const int port = fake.bind_to_any_port("127.0.0.1");
  std::thread t([&] { fake.listen_after_bind(); });
  Proc pull({DdqBinary(), "pull", "--server", "http://127.0.0.1:" + std::to_string(port), "--out",
             d + "/got.ddq"},
            d + "/p.out", d + "/p.err");
  ASSERT_TRUE(pull.Wait(60));
  fake.stop();
  t.join();
  EXPECT_EQ(pull.exit_code(), 1);
  EXPECT_NE(pull.err().find("checksum mismatch"), std::string::npos) << pull.err();
  EXPECT_FALSE(fs::exists(d + "/got.ddq"));
  EXPECT_FALSE(fs::exists(d + "/got.ddq.part"));
  fs::remove_all(d);
}

TEST(ModelServer, KillNineDuringPublishesLeavesTheIndexIntact) {
  const std::string d = TempDir("kill_publish");
  Server server(d, {"--keep-last", "100000"});
  uint64_t version = 1;
  size_t listed_before = 0;
  for (int round = 0; round < 3; ++round) {
    ASSERT_NO_FATAL_FAILURE(server.Start());
    // Pushes as fast as the server takes them, from another thread, until the kill.
    std::atomic<bool> done{false};
    std::atomic<int> accepted{0};
    std::thread pusher([&, url = server.url()] {
      httplib::Client c(url);
      while (!done) {
        const uint64_t v = version++;
        auto r = c.Post("/v1/snapshots", MakeSnapshot(v, 0.01 * double(v % 90)),
                        "application/octet-stream");
        if (r && r->status == 201) ++accepted;
      }
    });
    // Killed once pushes are landing (the first can take longer than 150 ms under TSan), a
    // different time into them each round.
    for (int waited = 0; accepted.load() == 0 && waited < 3000; ++waited)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::milliseconds(50 + 170 * round));
    ASSERT_NO_FATAL_FAILURE(server.Kill9());
    done = true;
    pusher.join();
    ASSERT_GT(accepted.load(), 0);
    // The store opens, and everything its index names downloads and verifies.
    ASSERT_NO_FATAL_FAILURE(server.Start());
    auto c = server.Client();
    auto r = c.Get("/v1/snapshots?limit=1000");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200);
    const json page = json::parse(r->body);
    const size_t listed = page["snapshots"].size();
    EXPECT_GE(listed, listed_before + size_t(accepted.load()) - 1)
        << "accepted pushes were lost (one may have been in flight at the kill)";
    for (const json& e : page["snapshots"]) {
      auto got = c.Get("/v1/snapshots/" + std::to_string(e["id"].get<uint64_t>()));
      ASSERT_TRUE(got);
      ASSERT_EQ(got->status, 200);
      EXPECT_EQ(ToHex(Sha256(got->body)), e["sha256"].get<std::string>());
    }
    listed_before = listed;
    ASSERT_NO_FATAL_FAILURE(server.Kill9());
  }
  fs::remove_all(d);
}

TEST(ModelServer, RetentionHoldsUnderAStreamOfPublishes) {
  const std::string d = TempDir("retention");
  Server server(d, {"--keep-last", "3"});
  ASSERT_NO_FATAL_FAILURE(server.Start());
  auto c = server.Client();
  for (uint64_t v = 1; v <= 20; ++v) {
    // Version 5 is the best; version 2 is pinned.
    auto r = Push(c, MakeSnapshot(v, v == 5 ? 0.99 : 0.5), v == 2 ? "?pin=1" : "");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }
  auto r = c.Get("/v1/snapshots");
  ASSERT_TRUE(r);
  const json listing = json::parse(r->body);
  std::vector<uint64_t> versions;
  for (const json& e : listing["snapshots"]) versions.push_back(e["version"]);
  EXPECT_EQ(versions, (std::vector<uint64_t>{20, 19, 18, 5, 2}));
  size_t blobs = 0;
  for ([[maybe_unused]] const auto& f : fs::directory_iterator(d + "/store/blobs")) ++blobs;
  EXPECT_EQ(blobs, 5u);
  r = c.Get("/v1/snapshots/best/meta");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["version"], 5);
  // Unpinning lets retention take it.
  r = c.Delete("/v1/snapshots/" +
               std::to_string(
                   json::parse(c.Get("/v1/snapshots?offset=4&limit=1")->body)["snapshots"][0]["id"]
                       .get<uint64_t>()) +
               "/pin");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(json::parse(c.Get("/v1/snapshots")->body)["total"], 4);
  fs::remove_all(d);
}

}  // namespace
}  // namespace ddq
