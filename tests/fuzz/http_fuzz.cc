// fuzz_http: the model server's request handling without a socket. Each input is one raw
// HTTP/1.1 request (request line, headers, body) handed to ModelServer::HandleRequestBytes,
// which runs cpp-httplib's request parser and then the server's own pre-routing checks (header
// limit, snapshot id, path, token), routes and handlers (listing with offset/limit, downloads
// with ETag/If-None-Match/Range, ONNX export, pushes verified by the store, pins) on a store in
// a temporary directory seeded with two small policies. A response must start with a status line.
// cpp-httplib is Debian's compiled library, so its parser runs uninstrumented: the fuzzer is
// guided by the server's code, not by httplib's.
#include <google/protobuf/stubs/logging.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "core/policy/policy.h"
#include "core/policy/q_policy.h"
#include "model_server/server.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

// A server on a store in a temporary directory that is removed at exit.
struct Fixture {
  std::string dir;
  std::unique_ptr<ddq::ModelServer> server;
  Fixture() {
    namespace fs = std::filesystem;
    dir = (fs::temp_directory_path() / "ddq-fuzz-http-XXXXXX").string();
    if (!mkdtemp(dir.data())) std::abort();
    ddq::ModelServerOptions o;
    o.store_dir = dir + "/store";
    o.listen = false;
    o.push_token = "push-secret";  // reads open, writes need a token: both paths are reachable
    o.retention.keep_last = 4;     // accepted pushes still leave the store small
    o.max_body_bytes = 1 << 20;
    server = std::make_unique<ddq::ModelServer>(o);
    // Two policies (store ids 1 and 2) to list, download, export and pin.
    const ddq::DdqConfig cfg = ddq::fuzz::SmallRunConfig();
    ddq::Rng rng(1);
    const ddq::nn::Mlp q(ddq::QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
    for (uint64_t version : {1, 2})
      server->store().Add(ddq::PolicySnapshotBytes(cfg, q, version, "fuzz-run"), "seed");
  }
  ~Fixture() {
    server.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

}  // namespace

// Protobuf logs every string field that is not UTF-8; at thousands of inputs a second that is
// most of the time. The parse result is what the target checks.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  spdlog::set_level(spdlog::level::off);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Fixture f;
  const std::string response = f.server->HandleRequestBytes(ddq::fuzz::Bytes(data, size));
  if (!response.empty() && response.compare(0, 5, "HTTP/") != 0) __builtin_trap();
  return 0;
}
