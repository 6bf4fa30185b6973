#include "core/io/snapshot_io.h"

#include <gmock/gmock.h>
#include <google/protobuf/stubs/logging.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

#include "core/io/sha256.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

// A payload with every byte value, NULs included.
std::string TestPayload(size_t n) {
  std::string s(n, '\0');
  for (size_t i = 0; i < n; ++i) s[i] = char((i * 131 + 7) & 0xff);
  return s;
}

// The message of the SnapshotError that `f` throws (fails the test if it throws nothing).
std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const SnapshotError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no SnapshotError thrown";
  return "";
}

std::vector<std::string> FileNames(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// Each test gets a fresh directory of its own under the gtest temp dir.
class SnapshotIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = ddq::testing::ScratchDir() + "/ddq_snapshot_io_" + std::to_string(::getpid()) + "_" +
           info->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return dir_ + "/" + name; }

  std::string dir_;
};

// --- The envelope ---

TEST_F(SnapshotIoTest, EnvelopeRoundTripsThroughAFile) {
  const std::string payload = TestPayload(5000);
  WriteEnvelope(Path("a.ddq"), "checkpoint", payload);
  EXPECT_EQ(ReadEnvelope(Path("a.ddq"), "checkpoint"), payload);
  // Overwriting replaces the content.
  WriteEnvelope(Path("a.ddq"), "checkpoint", "second");
  EXPECT_EQ(ReadEnvelope(Path("a.ddq"), "checkpoint"), "second");
}

TEST_F(SnapshotIoTest, EmptyPayloadRoundTrips) {
  WriteEnvelope(Path("e.ddq"), "snapshot", "");
  EXPECT_EQ(ReadEnvelope(Path("e.ddq"), "snapshot"), "");
  EXPECT_EQ(ParseEnvelope(BuildEnvelope("snapshot", ""), "snapshot", "mem"), "");
}

TEST_F(SnapshotIoTest, WrittenFileHasExactlyTheBuiltEnvelopeBytes) {
  for (const size_t n : {0, 1, 127, 128, 20000}) {
    const std::string payload = TestPayload(n);
    WriteEnvelope(Path("b.ddq"), "snapshot", payload);
    EXPECT_EQ(ReadBytes(Path("b.ddq")), BuildEnvelope("snapshot", payload)) << n;
  }
}

TEST_F(SnapshotIoTest, SnapshotHasAChecksumFileThatSha256sumAccepts) {
  pb::Snapshot snap;
  snap.set_algorithm("ddq");
  snap.set_episodes(12);
  WriteSnapshot(Path("s.ddq"), snap);
  std::ifstream f(Path("s.ddq"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), {});
  std::ifstream side(Path("s.ddq.sha256"));
  std::string line;
  std::getline(side, line);
  EXPECT_EQ(line, ToHex(Sha256(bytes)) + "  s.ddq");
  // The real tool agrees, and refuses a changed file.
  const std::string check =
      "cd '" + dir_ + "' && sha256sum --quiet -c s.ddq.sha256 >/dev/null 2>&1";
  EXPECT_EQ(std::system(check.c_str()), 0);
  std::ofstream(Path("s.ddq"), std::ios::app) << "x";
  EXPECT_NE(std::system(check.c_str()), 0);
}

TEST(SnapshotEnvelope, ParseEnvelopeRoundTripsInMemory) {
  const std::string payload = TestPayload(300);
  EXPECT_EQ(ParseEnvelope(BuildEnvelope("snapshot", payload), "snapshot", "http://x/1"), payload);
}

TEST(SnapshotEnvelope, EmptyKindIsAProgrammingError) {
  EXPECT_THROW(BuildEnvelope("", "x"), std::invalid_argument);
}

TEST_F(SnapshotIoTest, TruncatedFileIsRefusedAtEveryLength) {
  const std::string full = BuildEnvelope("checkpoint", TestPayload(300));
  // Every prefix in memory: the header, inside the magic, the payload, the checksum, the kind,
  // and the boundaries between them.
  for (size_t len = 0; len < full.size(); ++len) {
    const std::string msg =
        ErrorOf([&] { ParseEnvelope(full.substr(0, len), "checkpoint", "cut.ddq"); });
    EXPECT_THAT(msg, HasSubstr("cut.ddq: truncated")) << "length " << len;
  }
  // And a few through real files, 0 bytes included.
  for (const size_t len : {size_t(0), size_t(1), size_t(14), full.size() / 2, full.size() - 1}) {
    WriteBytes(Path("t.ddq"), full.substr(0, len));
    EXPECT_THAT(ErrorOf([&] { ReadEnvelope(Path("t.ddq"), "checkpoint"); }),
                HasSubstr(Path("t.ddq") + ": truncated"))
        << "length " << len;
  }
  EXPECT_THAT(ErrorOf([&] { ParseEnvelope("", "checkpoint", "z"); }), HasSubstr("0 bytes"));
}

TEST_F(SnapshotIoTest, FlippedPayloadByteIsAChecksumMismatch) {
  WriteEnvelope(Path("f.ddq"), "snapshot", TestPayload(1000));
  std::string bytes = ReadBytes(Path("f.ddq"));
  bytes[bytes.size() / 2] ^= 0x10;  // well inside the 1000-byte payload
  WriteBytes(Path("f.ddq"), bytes);
  const std::string msg = ErrorOf([&] { ReadEnvelope(Path("f.ddq"), "snapshot"); });
  EXPECT_THAT(msg, HasSubstr(Path("f.ddq") + ": checksum mismatch"));
}

// Whatever single bit is flipped (header, magic, lengths, payload, checksum, kind), the file is
// refused rather than read as something else.
TEST(SnapshotEnvelope, EverySingleBitFlipIsRefused) {
  // Flips inside the text fields make protobuf log about invalid UTF-8; keep the output clean.
  const auto old_handler = google::protobuf::SetLogHandler(nullptr);
  const std::string full = BuildEnvelope("snapshot", TestPayload(40));
  for (size_t i = 0; i < full.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string bad = full;
      bad[i] ^= char(1 << bit);
      EXPECT_THROW(ParseEnvelope(bad, "snapshot", "flip"), SnapshotError)
          << "byte " << i << " bit " << bit;
    }
  }
  google::protobuf::SetLogHandler(old_handler);
}

TEST_F(SnapshotIoTest, WrongMagicIsNotADdqSnapshot) {
  pb::SnapshotFile f;
  f.set_magic("other-format");
  f.set_kind("snapshot");
  f.set_payload("p");
  const Sha256Digest d = Sha256("p");
  f.set_sha256(d.data(), d.size());
  WriteBytes(Path("m.ddq"), f.SerializeAsString());
  EXPECT_THAT(ErrorOf([&] { ReadEnvelope(Path("m.ddq"), "snapshot"); }),
              HasSubstr(Path("m.ddq") + ": not a ddq snapshot: magic 'other-format'"));
  // A file of some other format altogether, e.g. a PNG, or text.
  EXPECT_THAT(ErrorOf([] { ParseEnvelope("\x89PNG\r\n\x1a\n", "snapshot", "png"); }),
              HasSubstr("png: not a ddq snapshot"));
  EXPECT_THAT(ErrorOf([] { ParseEnvelope("hello, world\n", "snapshot", "txt"); }),
              HasSubstr("txt: not a ddq snapshot"));
}

TEST_F(SnapshotIoTest, WrongKindIsRefused) {
  WriteEnvelope(Path("k.ddq"), "checkpoint", "payload");
  EXPECT_THAT(ErrorOf([&] { ReadEnvelope(Path("k.ddq"), "snapshot"); }),
              HasSubstr(Path("k.ddq") + ": wrong kind 'checkpoint', expected 'snapshot'"));
}

TEST_F(SnapshotIoTest, MissingFileOrDirectoryIsRefusedByName) {
  EXPECT_THAT(ErrorOf([&] { ReadEnvelope(Path("nope.ddq"), "snapshot"); }),
              HasSubstr(Path("nope.ddq") + ": cannot open: No such file or directory"));
  EXPECT_THAT(ErrorOf([&] { ReadEnvelope(dir_, "snapshot"); }), HasSubstr("not a regular file"));
}

// --- Atomic writes ---

TEST_F(SnapshotIoTest, AtomicWriteLeavesNoTemporaries) {
  for (int i = 0; i < 3; ++i) WriteEnvelope(Path("s.ddq"), "snapshot", TestPayload(100 * i));
  EXPECT_EQ(FileNames(dir_), std::vector<std::string>{"s.ddq"});
}

TEST_F(SnapshotIoTest, WritingIntoAMissingDirectoryThrowsAndCreatesNothing) {
  const std::string path = Path("missing/s.ddq");
  const std::string msg = ErrorOf([&] { WriteEnvelope(path, "snapshot", "x"); });
  EXPECT_THAT(msg, HasSubstr(path + ": cannot create temporary file"));
  EXPECT_FALSE(fs::exists(Path("missing")));
  EXPECT_TRUE(FileNames(dir_).empty());
}

// A write that fails midway (here: the file-size limit, which binds root too) leaves the old
// file as it was and no temporary behind.
TEST_F(SnapshotIoTest, FailedWriteLeavesTheOldFileIntact) {
  const std::string path = Path("old.ddq");
  WriteEnvelope(path, "snapshot", "the old content");
  const std::string before = ReadBytes(path);

  struct rlimit saved;
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  struct rlimit small = saved;
  small.rlim_cur = 64 * 1024;                             // bytes
  const auto old_signal = std::signal(SIGXFSZ, SIG_IGN);  // get EFBIG instead of dying
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string msg = ErrorOf([&] { WriteEnvelope(path, "snapshot", TestPayload(200 * 1024)); });
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &saved), 0);
  std::signal(SIGXFSZ, old_signal);

  EXPECT_THAT(msg, HasSubstr(path + ": cannot write temporary file"));
  EXPECT_EQ(ReadBytes(path), before);
  EXPECT_EQ(ReadEnvelope(path, "snapshot"), "the old content");
  EXPECT_EQ(FileNames(dir_), std::vector<std::string>{"old.ddq"});
}

// --- Snapshots and their tensors ---

pb::Snapshot TestSnapshot() {
  pb::Snapshot s;
  s.set_format_version(1);
  s.set_version(12);
  s.set_updates(3400);
  s.set_env_steps(123456789);
  s.set_episodes(4321);
  s.set_config_yaml("arena:\n  substeps: 4\n");
  s.set_algorithm("ddq");
  pb::Tensor* w = s.add_q_network();
  w->set_name("q.0.weight");
  w->add_shape(4);
  w->add_shape(3);
  for (int i = 0; i < 12; ++i) w->add_data(0.25f * float(i) - 1.0f);
  pb::Tensor* b = s.add_q_network();
  b->set_name("q.0.bias");
  b->add_shape(4);
  for (int i = 0; i < 4; ++i) b->add_data(float(i));
  s.mutable_eval()->set_episodes(100);
  s.mutable_eval()->set_achievement_rate(0.97);
  return s;
}

const std::vector<LayerShape> kTestLayers = {{"q.0.weight", {4, 3}}, {"q.0.bias", {4}}};

TEST_F(SnapshotIoTest, SnapshotRoundTrips) {
  const pb::Snapshot s = TestSnapshot();
  WriteSnapshot(Path("snap.ddq"), s);
  const pb::Snapshot r = ReadSnapshot(Path("snap.ddq"));
  EXPECT_EQ(r.SerializeAsString(), s.SerializeAsString());
  EXPECT_EQ(r.version(), 12u);
  EXPECT_EQ(r.algorithm(), "ddq");
  EXPECT_DOUBLE_EQ(r.eval().achievement_rate(), 0.97);
  EXPECT_NO_THROW(CheckTensors(r.q_network(), kTestLayers, "snap q_network"));
  // The in-memory reader, as the model server uses it on a download.
  EXPECT_EQ(ParseSnapshot(ReadBytes(Path("snap.ddq")), "http://host/snap").SerializeAsString(),
            s.SerializeAsString());
  // A checkpoint is not a snapshot.
  WriteEnvelope(Path("ckpt.ddq"), "checkpoint", s.SerializeAsString());
  EXPECT_THAT(ErrorOf([&] { ReadSnapshot(Path("ckpt.ddq")); }), HasSubstr("wrong kind"));
}

TEST(CheckTensors, WrongShapeNamesLayerAndBothShapes) {
  pb::Snapshot s = TestSnapshot();
  s.mutable_q_network(0)->set_shape(1, 4);  // [4,4] with 12 values
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f.ddq q_network"); }),
              HasSubstr("f.ddq q_network: layer 'q.0.weight' has shape [4,4], expected [4,3]"));
  s = TestSnapshot();
  s.mutable_q_network(1)->add_shape(1);  // a rank change: [4,1]
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("layer 'q.0.bias' has shape [4,1], expected [4]"));
}

TEST(CheckTensors, TheRequestedMessageFormat) {
  google::protobuf::RepeatedPtrField<pb::Tensor> got;
  pb::Tensor* t = got.Add();
  t->set_name("q.0.weight");
  t->add_shape(64);
  t->add_shape(31);
  t->mutable_data()->Resize(64 * 31, 0.0f);
  EXPECT_THAT(ErrorOf([&] {
                CheckTensors(got, {{"q.0.weight", {64, 30}}}, "x.ddq");
              }),
              HasSubstr("layer 'q.0.weight' has shape [64,31], expected [64,30]"));
}

TEST(CheckTensors, MissingExtraRenamedReorderedOrDuplicatedLayerIsRefused) {
  pb::Snapshot s = TestSnapshot();
  s.mutable_q_network()->RemoveLast();
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("f: missing layer 'q.0.bias'"));

  s = TestSnapshot();
  s.mutable_q_network(1)->set_name("q.0.b");
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("missing layer 'q.0.bias' (found unexpected layer 'q.0.b' instead)"));

  s = TestSnapshot();
  *s.add_q_network() = s.q_network(1);
  s.mutable_q_network(2)->set_name("q.1.bias");
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("unexpected layer 'q.1.bias'"));

  s = TestSnapshot();
  s.mutable_q_network()->SwapElements(0, 1);
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("layer 0 is 'q.0.bias', expected 'q.0.weight' (layers out of order)"));

  s = TestSnapshot();
  *s.add_q_network() = s.q_network(1);
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("layer 'q.0.bias' appears twice"));
}

TEST(CheckTensors, DataSizeMustMatchTheShape) {
  pb::Snapshot s = TestSnapshot();
  s.mutable_q_network(0)->mutable_data()->RemoveLast();
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("layer 'q.0.weight' has 11 values, its shape [4,3] needs 12"));
}

TEST(CheckTensors, NanOrInfIsRefused) {
  pb::Snapshot s = TestSnapshot();
  s.mutable_q_network(0)->set_data(5, std::numeric_limits<float>::quiet_NaN());
  s.mutable_q_network(0)->set_data(7, std::numeric_limits<float>::quiet_NaN());
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("layer 'q.0.weight' has 2 non-finite values (first: NaN at index 5)"));
  s = TestSnapshot();
  s.mutable_q_network(1)->set_data(3, -std::numeric_limits<float>::infinity());
  EXPECT_THAT(ErrorOf([&] { CheckTensors(s.q_network(), kTestLayers, "f"); }),
              HasSubstr("layer 'q.0.bias' has 1 non-finite value (first: -Inf at index 3)"));
}

// --- Rotating checkpoints ---

TEST_F(SnapshotIoTest, CheckpointPathsAndListingNewestFirst) {
  EXPECT_EQ(CheckpointPath("/a/b", 12), "/a/b/ckpt-000000012.ddq");
  EXPECT_EQ(CheckpointPath("/a/b/", 12), "/a/b/ckpt-000000012.ddq");
  EXPECT_EQ(CheckpointPath("/a", 12345678901ull), "/a/ckpt-12345678901.ddq");

  EXPECT_TRUE(ListCheckpoints(Path("no-such-dir")).empty());
  for (const uint64_t i : {3ull, 10ull, 1ull, 1000000000ull})
    WriteEnvelope(CheckpointPath(dir_, i), "c", "");
  // Not checkpoints: a temporary, another file, a non-canonical name, a directory.
  WriteBytes(CheckpointPath(dir_, 99) + ".tmp.123.0", "partial");
  WriteBytes(Path("notes.txt"), "x");
  WriteBytes(Path("ckpt-7.ddq"), "x");
  fs::create_directory(CheckpointPath(dir_, 50));
  EXPECT_EQ(ListCheckpoints(dir_),
            (std::vector<std::string>{CheckpointPath(dir_, 1000000000ull), CheckpointPath(dir_, 10),
                                      CheckpointPath(dir_, 3), CheckpointPath(dir_, 1)}));
}

TEST_F(SnapshotIoTest, LoadLatestGoodCheckpointFallsBackPastBadNewerFiles) {
  for (uint64_t i = 1; i <= 4; ++i)
    WriteEnvelope(CheckpointPath(dir_, i), "checkpoint", "state " + std::to_string(i));
  // Newest: a flipped payload byte. Next: truncated. Next: a snapshot, not a checkpoint.
  std::string b = ReadBytes(CheckpointPath(dir_, 4));
  b[b.size() - 50] ^= 1;  // in "state 4", before the checksum (34 bytes) and kind (12 bytes)
  WriteBytes(CheckpointPath(dir_, 4), b);
  b = ReadBytes(CheckpointPath(dir_, 3));
  WriteBytes(CheckpointPath(dir_, 3), b.substr(0, b.size() / 2));
  WriteEnvelope(CheckpointPath(dir_, 2), "snapshot", "state 2");

  const std::optional<LoadedCheckpoint> got = LoadLatestGoodCheckpoint(dir_, "checkpoint");
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->path, CheckpointPath(dir_, 1));
  EXPECT_EQ(got->payload, "state 1");
  ASSERT_EQ(got->skipped.size(), 3u);
  EXPECT_THAT(got->skipped[0], HasSubstr(CheckpointPath(dir_, 4) + ": checksum mismatch"));
  EXPECT_THAT(got->skipped[1], HasSubstr(CheckpointPath(dir_, 3) + ": truncated"));
  EXPECT_THAT(got->skipped[2], HasSubstr(CheckpointPath(dir_, 2) + ": wrong kind 'snapshot'"));
}

TEST_F(SnapshotIoTest, LoadLatestGoodCheckpointIsNulloptWhenNoneIsGood) {
  EXPECT_FALSE(LoadLatestGoodCheckpoint(dir_, "checkpoint").has_value());
  EXPECT_FALSE(LoadLatestGoodCheckpoint(Path("missing"), "checkpoint").has_value());
  WriteBytes(CheckpointPath(dir_, 5), "");
  std::vector<std::string> why;
  EXPECT_FALSE(LoadLatestGoodCheckpoint(dir_, "checkpoint", &why).has_value());
  ASSERT_EQ(why.size(), 1u);
  EXPECT_THAT(why[0], HasSubstr(CheckpointPath(dir_, 5) + ": truncated"));
}

TEST_F(SnapshotIoTest, PruneCheckpointsKeepsTheNewestN) {
  for (uint64_t i = 1; i <= 6; ++i) WriteEnvelope(CheckpointPath(dir_, i), "checkpoint", "s");
  WriteBytes(Path("keep-me.txt"), "not a checkpoint");
  PruneCheckpoints(dir_, 3);
  EXPECT_EQ(ListCheckpoints(dir_),
            (std::vector<std::string>{CheckpointPath(dir_, 6), CheckpointPath(dir_, 5),
                                      CheckpointPath(dir_, 4)}));
  PruneCheckpoints(dir_, 10);  // fewer than `keep`: nothing to delete
  EXPECT_EQ(ListCheckpoints(dir_).size(), 3u);
  PruneCheckpoints(dir_, 0);
  EXPECT_TRUE(ListCheckpoints(dir_).empty());
  EXPECT_TRUE(fs::exists(Path("keep-me.txt")));
  EXPECT_THROW(PruneCheckpoints(dir_, -1), std::invalid_argument);
}

}  // namespace
}  // namespace ddq

namespace ddq {
namespace {

// One run per folder: a second lock is refused with the holder's pid, and a released lock is
// free again (the kernel also drops it when the holder dies).
TEST(DirLock, ASecondRunInTheSameFolderIsRefused) {
  const std::string dir = ddq::testing::ScratchDir() + "/ddq_dirlock_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  {
    DirLock first(dir);
    try {
      DirLock second(dir);
      FAIL() << "two locks on one folder";
    } catch (const SnapshotError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("in use by another run"), std::string::npos) << what;
      EXPECT_NE(what.find("pid " + std::to_string(getpid())), std::string::npos) << what;
    }
  }
  DirLock again(dir);  // released with the first
  DirLock none("");    // no folder: nothing to lock
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ddq
