#include "model_server/store.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/io/files.h"
#include "core/io/snapshot_io.h"
#include "model_server/test_snapshots.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;

using testing::MakeSnapshot;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ddq::testing::OwnedDir(std::string("store_") +
                                  ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  size_t BlobCount() const {
    size_t n = 0;
    for ([[maybe_unused]] const auto& f : fs::directory_iterator(dir_ / "blobs")) ++n;
    return n;
  }
  fs::path dir_;
};

TEST(SnapshotIdTest, AcceptsOnlyTheFourForms) {
  for (const char* ok : {"latest", "best", "1", "42", "9999999999999999999",
                         "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef"})
    EXPECT_TRUE(ValidSnapshotId(ok)) << ok;
  for (const std::string& bad :
       {std::string(""), std::string(".."), std::string("../index.json"), std::string("%2e%2e"),
        std::string("0"), std::string("01"), std::string("-1"), std::string("1.5"),
        std::string("12345678901234567890"), std::string("a\0b", 3), std::string("LATEST"),
        std::string(64, 'A'), std::string(65, 'a'), std::string("best/onnx"), std::string(" 1")})
    EXPECT_FALSE(ValidSnapshotId(bad)) << bad;
}

TEST_F(StoreTest, AddsFindsAndDeduplicates) {
  SnapshotStore store(dir_.string(), {});
  const auto a = store.Add(MakeSnapshot(10, 0.5), "a");
  const auto b = store.Add(MakeSnapshot(20, 0.9), "b");
  const auto c = store.Add(MakeSnapshot(30, 0.7), "c");
  EXPECT_TRUE(a.added);
  EXPECT_EQ(a.snapshot.id, 1u);
  EXPECT_EQ(c.snapshot.id, 3u);
  EXPECT_EQ(b.snapshot.version, 20u);
  EXPECT_EQ(b.snapshot.episode, 200u);
  EXPECT_EQ(b.snapshot.run_id, "run-a");
  EXPECT_EQ(b.snapshot.config_sha256.size(), 64u);
  EXPECT_TRUE(b.snapshot.has_eval);
  EXPECT_DOUBLE_EQ(b.snapshot.eval.achievement_rate, 0.9);

  EXPECT_EQ(store.Find("latest")->id, 3u);
  EXPECT_EQ(store.Find("best")->id, 2u);
  EXPECT_EQ(store.Find("1")->version, 10u);
  EXPECT_EQ(store.Find(b.snapshot.sha256)->id, 2u);
  EXPECT_FALSE(store.Find("4"));
  EXPECT_FALSE(store.Find(std::string(64, 'f')));

  // The same bytes again: no new entry, no new blob.
  const auto again = store.Add(MakeSnapshot(20, 0.9), "b again");
  EXPECT_FALSE(again.added);
  EXPECT_EQ(again.snapshot.id, 2u);
  EXPECT_EQ(store.size(), 3u);
  EXPECT_EQ(BlobCount(), 3u);

  // Newest first, paged.
  const auto page = store.List(1, 5);
  ASSERT_EQ(page.size(), 2u);
  EXPECT_EQ(page[0].id, 2u);
  EXPECT_EQ(page[1].id, 1u);
  EXPECT_TRUE(store.List(3, 5).empty());

  // The lease holds the stored bytes exactly.
  auto lease = store.Lease("2");
  ASSERT_TRUE(lease);
  EXPECT_EQ(ToHex(Sha256(lease->bytes())), b.snapshot.sha256);
}

TEST_F(StoreTest, RefusesWhatIsNotAPolicySnapshot) {
  SnapshotStore store(dir_.string(), {});
  std::string bytes = MakeSnapshot(1, 0.5);
  bytes[bytes.size() / 2] ^= 0x5a;
  EXPECT_THROW(store.Add(bytes, "corrupt"), SnapshotError);
  EXPECT_THROW(store.Add("not a snapshot at all", "garbage"), SnapshotError);
  EXPECT_THROW(store.Add(BuildEnvelope(kCheckpointKind, "x"), "a checkpoint"), SnapshotError);
  EXPECT_EQ(store.size(), 0u);
  EXPECT_EQ(BlobCount(), 0u);
}

TEST_F(StoreTest, RetentionKeepsTheLastKTheBestOfEachRunAndThePinned) {
  SnapshotStore store(dir_.string(), {/*keep_last=*/3, /*keep_best=*/true});
  store.Add(MakeSnapshot(1, 0.95), "best of run a");           // id 1
  store.Add(MakeSnapshot(2, 0.10, "run-b"), "best of run b");  // id 2
  store.Add(MakeSnapshot(3, 0.20), "pinned", /*pin=*/true);    // id 3
  for (uint64_t v = 4; v <= 12; ++v) store.Add(MakeSnapshot(v, 0.3), "stream");
  std::vector<uint64_t> ids;
  for (const auto& s : store.List(0, 100)) ids.push_back(s.id);
  EXPECT_EQ(ids, (std::vector<uint64_t>{12, 11, 10, 3, 2, 1}));
  EXPECT_EQ(BlobCount(), 6u);
  EXPECT_EQ(store.Find("best")->id, 1u);

  // Unpinning lets retention drop it at once.
  ASSERT_TRUE(store.SetPinned("3", false));
  EXPECT_FALSE(store.Find("3"));
  EXPECT_EQ(BlobCount(), 5u);
  EXPECT_FALSE(store.SetPinned("3", true));
}

// A restarted learner comes to an eval point again: the run's newer snapshot at that episode
// replaces the older, so the store holds each of a run's eval points once; another run's and a
// pinned one stay.
TEST_F(StoreTest, ARunsSnapshotAtAnEpisodeItHoldsAlreadySupersedesItUnlessPinned) {
  {
    SnapshotStore store(dir_.string(), {});
    store.Add(MakeSnapshot(1, 0.5, "run-a", true, 1000), "run a at 1000");  // id 1
    store.Add(MakeSnapshot(2, 0.6, "run-b", true, 1000), "run b at 1000");  // id 2
    const auto again = store.Add(MakeSnapshot(3, 0.7, "run-a", true, 1000), "restarted");
    EXPECT_TRUE(again.added);
    EXPECT_EQ(again.removed_ids, std::vector<uint64_t>{1});
    store.Add(MakeSnapshot(4, 0.5, "run-a", true, 2000), "pinned", /*pin=*/true);  // id 4
    store.Add(MakeSnapshot(5, 0.5, "run-a", true, 2000), "restarted again");       // id 5
  }
  SnapshotStore reopened(dir_.string(), {});
  std::vector<uint64_t> ids;
  for (const auto& s : reopened.List(0, 100)) ids.push_back(s.id);
  EXPECT_EQ(ids, (std::vector<uint64_t>{5, 4, 3, 2}));
  EXPECT_EQ(BlobCount(), 4u);
  EXPECT_DOUBLE_EQ(reopened.Find("3")->eval.achievement_rate, 0.7);
}

TEST_F(StoreTest, ALeasedSnapshotKeepsItsFileUntilTheDownloadEnds) {
  SnapshotStore store(dir_.string(), {/*keep_last=*/1, /*keep_best=*/false});
  store.Add(MakeSnapshot(1, 0.5), "first");
  auto lease = store.Lease("1");
  ASSERT_TRUE(lease);
  const std::string blob = (dir_ / "blobs" / (lease->meta().sha256 + ".ddq")).string();
  store.Add(MakeSnapshot(2, 0.5), "second");  // drops id 1 from the index
  EXPECT_FALSE(store.Find("1"));
  EXPECT_TRUE(fs::exists(blob));
  EXPECT_EQ(store.PendingDeletes(), 1u);
  EXPECT_EQ(ToHex(Sha256(lease->bytes())), lease->meta().sha256);
  lease.reset();
  EXPECT_FALSE(fs::exists(blob));
  EXPECT_EQ(store.PendingDeletes(), 0u);
}

TEST_F(StoreTest, ReopensCleansUpAndDropsEntriesWithoutTheirFile) {
  std::string sha2;
  {
    SnapshotStore store(dir_.string(), {});
    store.Add(MakeSnapshot(1, 0.5), "one");
    sha2 = store.Add(MakeSnapshot(2, 0.6), "two").snapshot.sha256;
    store.Add(MakeSnapshot(3, 0.7), "three");
  }
  // What a crash leaves: a blob the index never named, a temporary, and (by hand) a lost blob.
  { std::ofstream(dir_ / "blobs" / (std::string(64, 'e') + ".ddq")) << "orphan"; }
  { std::ofstream(dir_ / "index.json.tmp.123.0") << "{"; }
  fs::remove(dir_ / "blobs" / (sha2 + ".ddq"));

  SnapshotStore store(dir_.string(), {});
  std::vector<uint64_t> ids;
  for (const auto& s : store.List(0, 100)) ids.push_back(s.id);
  EXPECT_EQ(ids, (std::vector<uint64_t>{3, 1}));
  EXPECT_EQ(BlobCount(), 2u);
  EXPECT_FALSE(fs::exists(dir_ / "index.json.tmp.123.0"));
  // Ids are never reused.
  EXPECT_EQ(store.Add(MakeSnapshot(4, 0.1), "four").snapshot.id, 4u);
}

TEST_F(StoreTest, RefusesACorruptIndexAndLeavesItAlone) {
  {
    SnapshotStore store(dir_.string(), {});
    store.Add(MakeSnapshot(1, 0.5), "one");
  }
  { std::ofstream(dir_ / "index.json", std::ios::trunc) << "{\"format\": 1, \"snapsh"; }
  try {
    SnapshotStore store(dir_.string(), {});
    FAIL() << "a corrupt index was accepted";
  } catch (const SnapshotError& e) {
    EXPECT_NE(std::string(e.what()).find("index.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not a valid store index"), std::string::npos);
  }
  EXPECT_EQ(ReadFileBounded((dir_ / "index.json").string(), 1 << 20), "{\"format\": 1, \"snapsh");
  EXPECT_EQ(BlobCount(), 1u);  // nothing deleted on the strength of an unreadable index
}

}  // namespace
}  // namespace ddq
