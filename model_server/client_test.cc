// ModelClient::Pull (`ddq pull`) against a model server scripted by each test, on 127.0.0.1:
// every way a download can go wrong, the reason it reports, and what it leaves on disk. A
// failure never touches `out` (here always a good file an earlier pull left), and removes the
// .part exactly when its bytes cannot become the snapshot.
#include "model_server/client.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "core/io/files.h"
#include "core/io/sha256.h"
#include "model_server/test_snapshots.h"

// After the project headers (see model_server/server.cc).
#include <httplib.h>

namespace ddq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr size_t kCut = 30000;  // where a dropped connection ends the first reply, in bytes

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// `bytes` as the model server sends a snapshot: ETag = the quoted `etag`, and a Range answered
// with a 206 from the byte asked for (httplib cuts it out of the provider). With `cut_at`, the
// connection is dropped once the bytes before that offset are out, as by a killed server.
void ServeBytes(httplib::Response& res, std::string bytes, const std::string& etag,
                size_t cut_at = std::string::npos) {
  res.set_header("ETag", "\"" + etag + "\"");
  res.set_header("Accept-Ranges", "bytes");
  auto data = std::make_shared<const std::string>(std::move(bytes));
  res.set_content_provider(data->size(), "application/octet-stream",
                           [data, cut_at](size_t offset, size_t length, httplib::DataSink& sink) {
                             const size_t end =
                                 std::min(offset + std::min(length, size_t(16) << 10), cut_at);
                             if (end <= offset)
                               return false;  // httplib closes the connection mid-body
                             return sink.write(data->data() + offset, end - offset);
                           });
}

// An error reply with the model server's {"error"} body. httplib would cut a Range out of the
// body too (the model server drops the ranges of every error reply for that reason).
void ServeError(const httplib::Request& req, httplib::Response& res, int status,
                const std::string& reason) {
  const_cast<httplib::Request&>(req).ranges.clear();
  res.status = status;
  res.set_content(json({{"error", reason}}).dump(), "application/json");
}

// The test's model server: /meta and the snapshot route answer through handlers the test sets.
// `call` counts the snapshot route's requests from 0, and each one's Range header is kept.
class FakeServer {
 public:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&, int call)>;

  FakeServer() {
    http_.set_keep_alive_timeout(1);
    http_.Get(R"(/v1/snapshots/([^/]+)/meta)",
              [this](const httplib::Request& req, httplib::Response& res) {
                Handler h;
                {
                  std::lock_guard<std::mutex> lock(mu_);
                  h = meta_;
                }
                h(req, res, 0);
              });
    http_.Get(R"(/v1/snapshots/([^/]+))",
              [this](const httplib::Request& req, httplib::Response& res) {
                Handler h;
                int call = 0;
                {
                  std::lock_guard<std::mutex> lock(mu_);
                  call = int(ranges_.size());
                  ranges_.push_back(req.get_header_value("Range"));
                  h = body_;
                }
                h(req, res, call);
              });
    port_ = http_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { http_.listen_after_bind(); });
    // A stop() before the listening loop has begun is lost, and the join would wait forever.
    for (int k = 0; k < 2000 && !http_.is_running(); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ~FakeServer() {
    http_.stop();
    thread_.join();
  }

  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  void SetMeta(const json& entry) {
    SetMetaHandler([entry](const httplib::Request&, httplib::Response& res, int) {
      res.set_content(entry.dump(), "application/json");
    });
  }
  void SetMetaHandler(Handler h) {
    std::lock_guard<std::mutex> lock(mu_);
    meta_ = std::move(h);
  }
  void SetBody(Handler h) {
    std::lock_guard<std::mutex> lock(mu_);
    body_ = std::move(h);
  }
  std::vector<std::string> ranges() {
    std::lock_guard<std::mutex> lock(mu_);
    return ranges_;
  }

 private:
  httplib::Server http_;
  int port_ = 0;
  std::thread thread_;
  std::mutex mu_;
  Handler meta_, body_;
  std::vector<std::string> ranges_;
};

class Pull : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / "ddq-pull-test-XXXXXX").string();
    ASSERT_NE(mkdtemp(dir_.data()), nullptr);
    out_ = dir_ + "/got.ddq";
    part_ = out_ + ".part";
    snap_ = testing::MakeSnapshot(7, 0.5);
    sha_ = ToHex(Sha256(snap_));
    old_ = testing::MakeSnapshot(6, 0.4);
    ASSERT_GT(snap_.size(), 2 * kCut);
    WriteFile(out_, old_);
    server_.SetMeta(Entry(1, snap_));
  }
  void TearDown() override { fs::remove_all(dir_); }

  static json Entry(uint64_t id, const std::string& bytes) {
    return {{"id", id}, {"sha256", ToHex(Sha256(bytes))}, {"size", bytes.size()}};
  }
  // Snapshot `snap_`, whole; or dropped after kCut bytes on the first request.
  void ServeWhole() {
    server_.SetBody([this](const httplib::Request&, httplib::Response& res, int) {
      ServeBytes(res, snap_, sha_);
    });
  }
  void ServeCutThenWhole() {
    server_.SetBody([this](const httplib::Request&, httplib::Response& res, int call) {
      ServeBytes(res, snap_, sha_, call == 0 ? kCut : std::string::npos);
    });
  }

  ModelClient::PullResult Run(double retry_seconds) {
    ModelClient client(server_.url());
    ModelClient::PullOptions o;
    o.retry_seconds = retry_seconds;
    o.log = [this](const std::string& line) { log_ += line + "\n"; };
    return client.Pull("latest", out_, o);
  }
  // A pull that must fail: its error, with what() and status() as the caller sees them.
  ModelServerError Fails(double retry_seconds = 0) {
    try {
      Run(retry_seconds);
    } catch (const ModelServerError& e) {
      return e;
    }
    ADD_FAILURE() << "the pull succeeded";
    return ModelServerError("", -1);
  }
  // A first pull dropped after kCut bytes, with no retries: it keeps the part for the next.
  void LeaveAPart() {
    ServeCutThenWhole();
    const ModelServerError e = Fails(0);
    EXPECT_NE(std::string(e.what()).find("no connection for 0 s; " + std::to_string(kCut) + " of " +
                                         std::to_string(snap_.size()) + " bytes are kept in " +
                                         part_ + " for the next pull"),
              std::string::npos)
        << e.what();
    EXPECT_EQ(e.status(), 0);
    EXPECT_TRUE(ReadFile(part_) == snap_.substr(0, kCut));
    EXPECT_EQ(ReadFile(part_ + ".sha256"), sha_ + "\n");
  }

  void ExpectNoPart() {
    EXPECT_FALSE(fs::exists(part_));
    EXPECT_FALSE(fs::exists(part_ + ".sha256"));
  }
  void ExpectOldUntouched() {
    EXPECT_TRUE(ReadFile(out_) == old_) << "a failed pull changed " << out_;
    EXPECT_FALSE(fs::exists(out_ + ".sha256"));
  }
  void ExpectGotTheSnapshot() {
    EXPECT_TRUE(ReadFile(out_) == snap_);
    EXPECT_EQ(ReadFile(out_ + ".sha256"), sha_ + "  got.ddq\n");
    ExpectNoPart();
  }
  static bool Has(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
  }

  FakeServer server_;
  std::string dir_, out_, part_, snap_, sha_, old_, log_;
};

TEST_F(Pull, ResumesInASecondRunFromThePartTheFirstLeft) {
  LeaveAPart();
  ExpectOldUntouched();
  const ModelClient::PullResult r = Run(0);
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", "bytes=30000-"}));
  EXPECT_EQ(r.resumes, 1);
  EXPECT_EQ(r.resumed_at, kCut);
  EXPECT_EQ(r.bytes, snap_.size());
  EXPECT_FALSE(r.unchanged);
  EXPECT_TRUE(Has(log_, "resuming " + part_ + " at byte 30000")) << log_;
  ExpectGotTheSnapshot();
}

TEST_F(Pull, ResumesWithinARunAfterALostConnection) {
  ServeCutThenWhole();
  const ModelClient::PullResult r = Run(20);
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", "bytes=30000-"}));
  EXPECT_EQ(r.resumes, 1);
  EXPECT_EQ(r.resumed_at, kCut);
  EXPECT_TRUE(Has(log_,
                  "connection lost (the connection was lost while reading the reply) at "
                  "byte 30000"))
      << log_;
  EXPECT_TRUE(Has(log_, "resuming at byte 30000")) << log_;
  ExpectGotTheSnapshot();
}

// Regression: the retry clock ran from the first loss of the whole download, so a second loss
// more than retry_seconds later failed at once, however many bytes had come in between. (The
// retry pause is 0.5 s: with 0.4 s the old code gave up at the second loss.)
TEST_F(Pull, TheRetryClockRestartsWithEachReplyThatBringsBytes) {
  server_.SetBody([this](const httplib::Request&, httplib::Response& res, int call) {
    ServeBytes(res, snap_, sha_, call == 0 ? 20000 : call == 1 ? 40000 : std::string::npos);
  });
  const ModelClient::PullResult r = Run(0.4);
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", "bytes=20000-", "bytes=40000-"}));
  EXPECT_EQ(r.resumes, 2);
  EXPECT_EQ(r.resumed_at, 40000u);
  ExpectGotTheSnapshot();
}

TEST_F(Pull, GivesUpWhenRetriesBringNoBytesAndKeepsThePart) {
  server_.SetBody([this](const httplib::Request&, httplib::Response& res, int) {
    ServeBytes(res, snap_, sha_, kCut);  // every reply ends at byte kCut: the resumes get none
  });
  const ModelServerError e = Fails(0.4);
  EXPECT_TRUE(Has(e.what(), "no connection for 0 s; 30000 of")) << e.what();
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", "bytes=30000-"}));
  EXPECT_TRUE(ReadFile(part_) == snap_.substr(0, kCut));
  EXPECT_EQ(ReadFile(part_ + ".sha256"), sha_ + "\n");
  ExpectOldUntouched();
}

TEST_F(Pull, RetriesAServerErrorLikeALostConnection) {
  server_.SetBody([this](const httplib::Request& req, httplib::Response& res, int call) {
    if (call == 0) return ServeError(req, res, 503, "restarting");
    ServeBytes(res, snap_, sha_);
  });
  const ModelClient::PullResult r = Run(20);
  EXPECT_TRUE(Has(log_, "connection lost (HTTP 503) at byte 0")) << log_;
  EXPECT_EQ(r.resumes, 0);
  ExpectGotTheSnapshot();
}

// Before the fix, the response handler cancelled every reply that was not this snapshot's 200
// or 206, httplib reported that as no response, and the 404, 4xx and ETag branches behind it
// never ran: the pull retried for retry_seconds and blamed the connection, keeping the part.
TEST_F(Pull, ASnapshotGoneFromTheServerIsNamedAndItsPartRemoved) {
  LeaveAPart();
  server_.SetBody([](const httplib::Request& req, httplib::Response& res, int) {
    ServeError(req, res, 404, "no snapshot 1");
  });
  const ModelServerError e = Fails(20);
  EXPECT_TRUE(Has(e.what(),
                  "snapshot latest: gone from the server (dropped by retention?): "
                  "HTTP 404: no snapshot 1"))
      << e.what();
  EXPECT_EQ(e.status(), 404);
  EXPECT_EQ(server_.ranges().size(), 2u) << "retried a 404";
  ExpectNoPart();
  ExpectOldUntouched();
}

TEST_F(Pull, ARefusalIsNamedAndKeepsThePartForTheNextPull) {
  LeaveAPart();
  server_.SetBody([](const httplib::Request& req, httplib::Response& res, int) {
    ServeError(req, res, 403, "token expired");
  });
  const ModelServerError e = Fails(20);
  EXPECT_TRUE(Has(e.what(), "HTTP 403: token expired; 30000 of")) << e.what();
  EXPECT_EQ(e.status(), 403);
  EXPECT_EQ(server_.ranges().size(), 2u) << "retried a 403";
  EXPECT_TRUE(ReadFile(part_) == snap_.substr(0, kCut));
  ExpectOldUntouched();
  ServeWhole();
  EXPECT_EQ(Run(0).resumed_at, kCut);
  ExpectGotTheSnapshot();
}

TEST_F(Pull, ARangeTheServerCannotServeDropsThePart) {
  LeaveAPart();
  server_.SetBody([](const httplib::Request& req, httplib::Response& res, int) {
    ServeError(req, res, 416, "range bytes=30000- is outside the snapshot's 100 bytes");
  });
  const ModelServerError e = Fails(20);
  EXPECT_TRUE(Has(e.what(), "the server cannot resume at byte 30000: HTTP 416: range")) << e.what();
  EXPECT_EQ(e.status(), 416);
  ExpectNoPart();
  ExpectOldUntouched();
}

TEST_F(Pull, AnEtagThatChangesBetweenTheFirstBytesAndTheResumeDropsThePart) {
  const std::string other = testing::MakeSnapshot(8, 0.5);
  server_.SetBody([&](const httplib::Request&, httplib::Response& res, int call) {
    if (call == 0) return ServeBytes(res, snap_, sha_, kCut);
    ServeBytes(res, other, ToHex(Sha256(other)));
  });
  const ModelServerError e = Fails(20);
  EXPECT_TRUE(Has(e.what(), "the server's copy changed during the download (its ETag is now " +
                                ToHex(Sha256(other)) + ", the snapshot's sha256 " + sha_ + ")"))
      << e.what();
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", "bytes=30000-"}));
  ExpectNoPart();
  ExpectOldUntouched();
}

TEST_F(Pull, ABodyWhoseEtagIsNotTheEntrysIsRefusedBeforeAByteIsKept) {
  const std::string other = testing::MakeSnapshot(8, 0.5);
  server_.SetBody([&](const httplib::Request&, httplib::Response& res, int) {
    ServeBytes(res, other, ToHex(Sha256(other)));
  });
  ModelServerError e = Fails(20);
  EXPECT_TRUE(Has(e.what(), "changed during the download")) << e.what();
  EXPECT_EQ(server_.ranges().size(), 1u);
  ExpectNoPart();
  ExpectOldUntouched();
  // No ETag at all (a proxy that strips it): the bytes cannot be matched to the entry.
  server_.SetBody([&](const httplib::Request&, httplib::Response& res, int) {
    res.set_content(snap_, "application/octet-stream");
  });
  e = Fails(20);
  EXPECT_TRUE(
      Has(e.what(), "the reply has no ETag, so its bytes cannot be matched to sha256 " + sha_))
      << e.what();
  ExpectNoPart();
  ExpectOldUntouched();
}

// Between two runs the id came to name another snapshot: the old part is not resumed into it.
TEST_F(Pull, APartOfAnotherSnapshotIsDroppedNotResumed) {
  LeaveAPart();
  const std::string other = testing::MakeSnapshot(8, 0.5);
  server_.SetMeta(Entry(2, other));
  server_.SetBody([&](const httplib::Request&, httplib::Response& res, int) {
    ServeBytes(res, other, ToHex(Sha256(other)));
  });
  const ModelClient::PullResult r = Run(0);
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", ""}));
  EXPECT_EQ(r.resumes, 0);
  EXPECT_TRUE(ReadFile(out_) == other);
  ExpectNoPart();
}

TEST_F(Pull, APartLargerThanTheSnapshotIsDroppedNotResumed) {
  WriteFile(part_, snap_ + "left over");
  WriteFile(part_ + ".sha256", sha_ + "\n");
  ServeWhole();
  EXPECT_EQ(Run(0).resumes, 0);
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{""}));
  ExpectGotTheSnapshot();
}

// Before the fix, a 200 to a Range request was cancelled as a lost connection, retried until
// retry_seconds and the part kept, so every later pull failed the same way.
TEST_F(Pull, AServerThatIgnoresRangeMakesItStartOverNotAppend) {
  LeaveAPart();
  server_.SetBody([this](const httplib::Request& req, httplib::Response& res, int) {
    const_cast<httplib::Request&>(req).ranges.clear();
    res.status = 200;
    ServeBytes(res, snap_, sha_);
  });
  const ModelClient::PullResult r = Run(0);
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", "bytes=30000-"}));
  EXPECT_TRUE(Has(log_, "the server ignored the Range and sent the whole snapshot; starting over"))
      << log_;
  EXPECT_EQ(r.resumed_at, 0u);
  EXPECT_EQ(r.bytes, snap_.size());
  ExpectGotTheSnapshot();
}

TEST_F(Pull, MoreBytesThanTheEntrysSizeAreRefusedAndThePartRemoved) {
  const std::string longer = snap_ + std::string(5000, 'x');
  // A whole reply that is too long; then a resume whose 206 runs past the end.
  server_.SetBody([&](const httplib::Request&, httplib::Response& res, int call) {
    if (call == 1) return ServeBytes(res, snap_, sha_, kCut);
    ServeBytes(res, longer, sha_);
  });
  const std::string want =
      "the server sent more than the snapshot's " + std::to_string(snap_.size()) + " bytes";
  ModelServerError e = Fails(0);
  EXPECT_TRUE(Has(e.what(), want)) << e.what();
  ExpectNoPart();
  ExpectOldUntouched();
  e = Fails(0);  // call 1: cut, the part is kept
  EXPECT_TRUE(Has(e.what(), "no connection")) << e.what();
  e = Fails(0);
  EXPECT_TRUE(Has(e.what(), want)) << e.what();
  EXPECT_EQ(server_.ranges(), (std::vector<std::string>{"", "", "bytes=30000-"}));
  ExpectNoPart();
  ExpectOldUntouched();
}

TEST_F(Pull, AChecksumMismatchIsRefusedAndThePartRemoved) {
  std::string tampered = snap_;
  tampered[tampered.size() - 40] ^= 0x20;
  server_.SetBody([&](const httplib::Request&, httplib::Response& res, int) {
    ServeBytes(res, tampered, sha_);
  });
  const ModelServerError e = Fails(0);
  EXPECT_TRUE(Has(e.what(), "checksum mismatch: the server says " + sha_ +
                                ", the download hashes to " + ToHex(Sha256(tampered))))
      << e.what();
  ExpectNoPart();
  ExpectOldUntouched();
}

TEST_F(Pull, BytesThatAreNotASnapshotAreRefusedAndThePartRemoved) {
  const std::string junk(50000, 'j');  // its checksum is right: only parsing can refuse it
  server_.SetMeta(Entry(1, junk));
  server_.SetBody([&](const httplib::Request&, httplib::Response& res, int) {
    ServeBytes(res, junk, ToHex(Sha256(junk)));
  });
  const ModelServerError e = Fails(0);
  EXPECT_TRUE(Has(e.what(), "not a usable snapshot: ")) << e.what();
  ExpectNoPart();
  ExpectOldUntouched();
}

TEST_F(Pull, AnEntryRefusedOrWithoutShaAndSizeIsNamedBeforeAnyFileIsMade) {
  server_.SetMetaHandler([](const httplib::Request& req, httplib::Response& res, int) {
    ServeError(req, res, 404, "no snapshot latest");
  });
  ModelServerError e = Fails(20);
  EXPECT_TRUE(Has(e.what(), "snapshot latest: HTTP 404: no snapshot latest")) << e.what();
  EXPECT_EQ(e.status(), 404);
  server_.SetMeta({{"id", 1}});
  e = Fails(20);
  EXPECT_TRUE(Has(e.what(),
                  "snapshot latest: the server's entry has no usable id, sha256 and "
                  "size"))
      << e.what();
  EXPECT_TRUE(server_.ranges().empty());
  ExpectNoPart();
  ExpectOldUntouched();
}

// A write that fails (a full disk, here a file size limit of 20000 bytes, with SIGXFSZ
// ignored so the write returns EFBIG): named, and the part removed.
TEST_F(Pull, AWriteThatFailsIsNamedAndThePartRemoved) {
  ServeWhole();
  rlimit before{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &before), 0);
  rlimit small = before;
  small.rlim_cur = 20000;
  const auto previous_handler = signal(SIGXFSZ, SIG_IGN);
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string what;
  try {
    Run(0);
  } catch (const ModelServerError& e) {
    what = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &before);
  signal(SIGXFSZ, previous_handler);
  EXPECT_TRUE(Has(what, "cannot write " + part_ + ": File too large")) << what;
  ExpectNoPart();
  ExpectOldUntouched();
}

// `out` is a directory: the verified part cannot be renamed into place. It is kept (it is
// right), and the error names both paths.
TEST_F(Pull, ARenameThatFailsIsNamedAndKeepsTheVerifiedPart) {
  fs::remove(out_);
  fs::create_directories(out_ + "/inside");
  ServeWhole();
  try {
    Run(0);
    ADD_FAILURE() << "the pull succeeded";
  } catch (const SnapshotError& e) {
    EXPECT_TRUE(Has(e.what(), out_ + ": cannot rename '" + part_ + "' into place: ")) << e.what();
  }
  EXPECT_TRUE(ReadFile(part_) == snap_);
  EXPECT_TRUE(fs::is_directory(out_ + "/inside"));
}

TEST_F(Pull, AFileThatAlreadyHoldsTheSnapshotIsLeftAlone) {
  WriteFile(out_, snap_);
  ServeWhole();
  const ModelClient::PullResult r = Run(0);
  EXPECT_TRUE(r.unchanged);
  EXPECT_TRUE(server_.ranges().empty());
  EXPECT_TRUE(ReadFile(out_) == snap_);
  ExpectNoPart();
}

}  // namespace
}  // namespace ddq
