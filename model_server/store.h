// The model server's snapshot store (docs/MODEL_SERVER.md): a directory of
// content-addressed snapshot files with one index.
//
//   DIR/index.json            every stored snapshot's metadata; written atomically, so a crash
//                             (kill -9 included) at any point leaves the old index or the new one
//   DIR/blobs/<sha256>.ddq    the snapshot files, named by the SHA-256 of their bytes
//
// A snapshot is added only after it verifies as a usable policy (envelope, checksum, embedded
// config, Q-network shapes), and its metadata is read from the snapshot itself, never taken from
// the caller. The blob is written before the index names it; a blob the index does not name
// (a crash between the two) is removed when the store next opens. Retention keeps the newest
// `keep_last`, the best by evaluation (BetterEval) of every run, and every pinned snapshot.
// A snapshot that retention drops while downloads hold it leaves the index at once but keeps its
// file until the last of them ends. Thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/task/metrics.h"

namespace ddq {

struct RetentionPolicy {
  int keep_last = 50;     // newest snapshots kept (by store id); >= 1
  bool keep_best = true;  // also keep each run's best by evaluation
};

// One stored snapshot, as listed.
struct StoredSnapshot {
  uint64_t id = 0;            // the store's own number: 1, 2, 3, ... in the order added
  std::string sha256;         // of the whole file (the blob's name, the HTTP ETag)
  uint64_t size = 0;          // bytes
  uint64_t version = 0;       // the learner's policy version
  uint64_t episode = 0;       // training episodes when it was taken
  uint64_t updates = 0;       // Q updates when it was taken
  std::string algorithm;      // "ddq" or "dqn"
  std::string run_id;         // empty for snapshots written before run ids existed
  std::string config_sha256;  // of the embedded resolved config
  int64_t created_unix_ms = 0;
  std::string producer;  // "ddq 0.1.0 (git ...)"; empty for snapshots written before
  bool has_eval = false;
  EvalMetrics eval;
  bool pinned = false;
};

// The listing's JSON object for one snapshot (docs/MODEL_SERVER.md); the index stores the same.
nlohmann::json SnapshotJson(const StoredSnapshot& s);

// The bytes of one stored snapshot, held for the length of a download. While any lease on a
// snapshot is alive its file is not deleted, even if retention has dropped it from the index.
class SnapshotStore;
class SnapshotLease {
 public:
  ~SnapshotLease();
  SnapshotLease(const SnapshotLease&) = delete;
  SnapshotLease& operator=(const SnapshotLease&) = delete;

  const StoredSnapshot& meta() const { return meta_; }
  const std::string& bytes() const { return *bytes_; }

 private:
  friend class SnapshotStore;
  SnapshotLease(SnapshotStore* store, StoredSnapshot meta, std::shared_ptr<const std::string> b)
      : store_(store), meta_(std::move(meta)), bytes_(std::move(b)) {}
  SnapshotStore* store_;
  StoredSnapshot meta_;
  std::shared_ptr<const std::string> bytes_;
};

class SnapshotStore {
 public:
  // Largest snapshot file accepted (bytes).
  static constexpr uint64_t kMaxSnapshotBytes = 256ull << 20;

  // Opens (creating if needed) the store at `dir`: reads the index, removes temporaries and
  // blobs the index does not name, and drops (with a warning) entries whose blob is missing or
  // does not match its digest. Throws SnapshotError naming the file when the index is not valid
  // JSON of the expected shape; it never rewrites an index it could not read.
  SnapshotStore(std::string dir, RetentionPolicy retention);
  ~SnapshotStore();

  struct AddResult {
    StoredSnapshot snapshot;
    bool added = false;                 // false: the same bytes were already stored
    std::vector<uint64_t> removed_ids;  // dropped by retention, or superseded (below)
  };
  // Verifies `bytes` as a policy snapshot (ParsePolicy, named by `origin`) and stores it; throws
  // SnapshotError / ConfigError with the reason when it is not one. Adding bytes already stored
  // returns the existing entry (and pins it, when `pin`). A snapshot of a run at an episode
  // the store holds one of that run for already replaces it, unless that one is pinned: a
  // restarted learner came to the episode again (ddq train, docs/SERVICE.md "Supervision").
  AddResult Add(const std::string& bytes, const std::string& origin, bool pin = false);

  // "latest" (highest id), "best" (BetterEval over all with an evaluation), a decimal store id,
  // or a 64-digit lower-case SHA-256. nullopt when nothing matches. The id must already be
  // valid (ValidSnapshotId).
  std::optional<StoredSnapshot> Find(const std::string& id) const;
  // The bytes of Find(id), leased for a download; nullptr when nothing matches.
  std::shared_ptr<SnapshotLease> Lease(const std::string& id);

  // Newest first: entries [offset, offset + limit).
  std::vector<StoredSnapshot> List(size_t offset, size_t limit) const;
  size_t size() const;
  // Sets or clears the pin; false when the id matches nothing. Unpinning may let retention drop
  // the snapshot at once.
  bool SetPinned(const std::string& id, bool pinned);

  // Files awaiting deletion until their leases end (for tests and /metrics).
  size_t PendingDeletes() const;
  const std::string& dir() const { return dir_; }

 private:
  friend class SnapshotLease;
  void Release(const std::string& sha256);
  void WriteIndexLocked() const;
  // Drops what retention does not keep from entries_; returns their ids, and their digests in
  // `doomed` for the caller to delete once the index no longer names them.
  std::vector<uint64_t> ApplyRetentionLocked(std::vector<std::string>* doomed);
  void DeleteBlobLocked(const std::string& sha256);
  std::optional<size_t> FindLocked(const std::string& id) const;
  std::string BlobPath(const std::string& sha256) const;

  std::string dir_;
  RetentionPolicy retention_;
  mutable std::mutex mu_;
  std::vector<StoredSnapshot> entries_;  // ascending id
  uint64_t next_id_ = 1;
  std::map<std::string, int> leases_;  // sha256 -> live leases
  std::set<std::string> pending_delete_;
  // Recently served bodies, by sha256, so a hot snapshot is read from disk once.
  std::map<std::string, std::shared_ptr<const std::string>> cache_;
};

// True for the ids Find accepts: "latest", "best", 1-19 decimal digits without a leading zero,
// or 64 lower-case hex digits. Anything else (dots, slashes, NUL, percent signs, overlong) is not
// an id, and a request naming it is refused before anything touches the filesystem.
bool ValidSnapshotId(const std::string& id);

}  // namespace ddq
