#include "model_server/store.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/io/files.h"
#include "core/io/sha256.h"
#include "core/policy/policy.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kIndexFormat = 1;
constexpr uint64_t kMaxIndexBytes = 64ull << 20;
// Served bodies kept in memory; past this the cache starts over.
constexpr size_t kMaxCacheBytes = 512ull << 20;

bool IsHex64(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

}  // namespace

nlohmann::json SnapshotJson(const StoredSnapshot& s) {
  json j = {{"id", s.id},
            {"sha256", s.sha256},
            {"size", s.size},
            {"version", s.version},
            {"episode", s.episode},
            {"updates", s.updates},
            {"algorithm", s.algorithm},
            {"run_id", s.run_id},
            {"config_sha256", s.config_sha256},
            {"created_unix_ms", s.created_unix_ms},
            {"producer", s.producer},
            {"pinned", s.pinned}};
  if (s.has_eval) {
    json m = {{"episodes", s.eval.episodes}};
    for (const EvalMetricField& f : EvalMetricFields()) m[f.name] = s.eval.*f.field;
    j["eval"] = m;
  }
  return j;
}

namespace {

StoredSnapshot FromJson(const json& j) {
  StoredSnapshot s;
  s.id = j.at("id").get<uint64_t>();
  s.sha256 = j.at("sha256").get<std::string>();
  if (!IsHex64(s.sha256)) throw std::runtime_error("sha256 is not 64 lower-case hex digits");
  s.size = j.at("size").get<uint64_t>();
  s.version = j.at("version").get<uint64_t>();
  s.episode = j.at("episode").get<uint64_t>();
  s.updates = j.value("updates", uint64_t(0));
  s.algorithm = j.value("algorithm", std::string());
  s.run_id = j.value("run_id", std::string());
  s.config_sha256 = j.value("config_sha256", std::string());
  s.created_unix_ms = j.value("created_unix_ms", int64_t(0));
  s.producer = j.value("producer", std::string());
  s.pinned = j.value("pinned", false);
  if (j.contains("eval")) {
    const json& m = j.at("eval");
    s.has_eval = true;
    s.eval.episodes = m.at("episodes").get<int>();
    for (const EvalMetricField& f : EvalMetricFields()) s.eval.*f.field = m.value(f.name, 0.0);
  }
  return s;
}

}  // namespace

bool ValidSnapshotId(const std::string& id) {
  if (id == "latest" || id == "best") return true;
  if (IsHex64(id)) return true;
  if (id.empty() || id.size() > 19 || id[0] == '0') return false;
  return std::all_of(id.begin(), id.end(), [](char c) { return c >= '0' && c <= '9'; });
}

SnapshotLease::~SnapshotLease() { store_->Release(meta_.sha256); }

SnapshotStore::SnapshotStore(std::string dir, RetentionPolicy retention)
    : dir_(std::move(dir)), retention_(retention) {
  if (retention_.keep_last < 1) throw std::invalid_argument("keep_last must be at least 1");
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "blobs", ec);
  if (ec) throw SnapshotError(dir_, "cannot create the store directory: " + ec.message());

  const std::string index_path = dir_ + "/index.json";
  if (fs::exists(index_path)) {
    const std::string text = ReadFileBounded(index_path, kMaxIndexBytes);
    try {
      const json j = json::parse(text);
      if (j.at("format").get<int>() != kIndexFormat)
        throw std::runtime_error("format " + j.at("format").dump() + " is not " +
                                 std::to_string(kIndexFormat));
      next_id_ = j.at("next_id").get<uint64_t>();
      for (const json& e : j.at("snapshots")) entries_.push_back(FromJson(e));
    } catch (const std::exception& e) {
      throw SnapshotError(index_path, std::string("not a valid store index: ") + e.what());
    }
    std::sort(entries_.begin(), entries_.end(),
              [](const StoredSnapshot& a, const StoredSnapshot& b) { return a.id < b.id; });
  }

  // Entries whose blob is gone or damaged are dropped; blobs nothing names are removed.
  bool changed = false;
  std::set<std::string> named;
  std::vector<StoredSnapshot> kept;
  for (StoredSnapshot& e : entries_) {
    const std::string path = BlobPath(e.sha256);
    try {
      const std::string bytes = ReadFileBounded(path, kMaxSnapshotBytes);
      if (bytes.size() != e.size || ToHex(Sha256(bytes)) != e.sha256)
        throw SnapshotError(path, "does not match its digest");
    } catch (const SnapshotError& err) {
      spdlog::warn("store: dropping snapshot {} from the index: {}", e.id, err.what());
      changed = true;
      continue;
    }
    next_id_ = std::max(next_id_, e.id + 1);
    named.insert(e.sha256);
    kept.push_back(std::move(e));
  }
  entries_ = std::move(kept);
  for (const auto& f : fs::directory_iterator(fs::path(dir_) / "blobs")) {
    const std::string name = f.path().filename().string();
    const bool blob =
        name.size() == 68 && name.ends_with(".ddq") && named.count(name.substr(0, 64));
    if (!blob) {
      spdlog::info("store: removing {} (not in the index)", f.path().string());
      fs::remove(f.path(), ec);
    }
  }
  for (const auto& f : fs::directory_iterator(dir_)) {
    const std::string name = f.path().filename().string();
    if (name.starts_with("index.json.tmp.")) fs::remove(f.path(), ec);
  }
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> doomed;
  if (!ApplyRetentionLocked(&doomed).empty()) changed = true;
  if (changed || !fs::exists(index_path)) WriteIndexLocked();
  for (const std::string& sha : doomed) DeleteBlobLocked(sha);
}

SnapshotStore::~SnapshotStore() = default;

std::string SnapshotStore::BlobPath(const std::string& sha256) const {
  return dir_ + "/blobs/" + sha256 + ".ddq";
}

void SnapshotStore::WriteIndexLocked() const {
  json list = json::array();
  for (const StoredSnapshot& e : entries_) list.push_back(SnapshotJson(e));
  const json j = {{"format", kIndexFormat}, {"next_id", next_id_}, {"snapshots", list}};
  WriteFileAtomic(dir_ + "/index.json", {j.dump(1) + "\n"});
}

SnapshotStore::AddResult SnapshotStore::Add(const std::string& bytes, const std::string& origin,
                                            bool pin) {
  if (bytes.size() > kMaxSnapshotBytes)
    throw SnapshotError(origin, "larger than " + std::to_string(kMaxSnapshotBytes) + " bytes");
  // Verified outside the lock: it parses the whole snapshot.
  const LoadedPolicy policy = ParsePolicy(bytes, origin);
  const pb::Snapshot& snap = policy.snapshot;
  StoredSnapshot s;
  s.sha256 = ToHex(Sha256(bytes));
  s.size = bytes.size();
  s.version = snap.version();
  s.episode = snap.episodes();
  s.updates = snap.updates();
  s.algorithm = snap.algorithm();
  s.run_id = snap.run_id();
  s.config_sha256 = ToHex(Sha256(snap.config_yaml()));
  s.created_unix_ms = snap.created_unix_ms();
  s.producer = snap.producer();
  s.has_eval = snap.has_eval() && snap.eval().episodes() > 0;
  if (s.has_eval) s.eval = EvalFromProto(snap.eval());
  s.pinned = pin;

  std::lock_guard<std::mutex> lock(mu_);
  AddResult r;
  for (StoredSnapshot& e : entries_) {
    if (e.sha256 != s.sha256) continue;
    if (pin && !e.pinned) {
      e.pinned = true;
      WriteIndexLocked();
    }
    r.snapshot = e;
    return r;
  }
  // The blob first: a crash before the index names it leaves an orphan that the next open
  // removes, never an index entry without its file.
  const std::string path = BlobPath(s.sha256);
  pending_delete_.erase(s.sha256);  // the same bytes, dropped earlier and still leased
  WriteFileAtomic(path, {bytes});
  const std::vector<StoredSnapshot> before = entries_;
  s.id = next_id_++;
  // A run's snapshot at an episode it has one for already supersedes it: the learner was
  // restarted from an earlier checkpoint and came to that episode again, and the older one is
  // of a branch of the run that died with it. A pinned one stays.
  std::vector<std::string> doomed;
  if (!s.run_id.empty()) {
    std::vector<StoredSnapshot> kept;
    for (StoredSnapshot& e : entries_) {
      if (e.run_id == s.run_id && e.episode == s.episode && !e.pinned) {
        r.removed_ids.push_back(e.id);
        doomed.push_back(e.sha256);
      } else {
        kept.push_back(std::move(e));
      }
    }
    entries_ = std::move(kept);
  }
  entries_.push_back(s);
  for (uint64_t id : ApplyRetentionLocked(&doomed)) r.removed_ids.push_back(id);
  try {
    WriteIndexLocked();
  } catch (...) {
    // The index on disk is still the old one; so is the store in memory, and the new blob is an
    // orphan the next open removes.
    entries_ = before;
    --next_id_;
    throw;
  }
  // Only once the index no longer names them: a crash before this leaves orphans, not holes.
  for (const std::string& sha : doomed) DeleteBlobLocked(sha);
  r.snapshot = s;
  r.added = true;
  return r;
}

std::vector<uint64_t> SnapshotStore::ApplyRetentionLocked(std::vector<std::string>* doomed) {
  std::set<uint64_t> keep;
  const size_t n = entries_.size();
  for (size_t k = n > size_t(retention_.keep_last) ? n - size_t(retention_.keep_last) : 0; k < n;
       ++k)
    keep.insert(entries_[k].id);
  if (retention_.keep_best) {
    std::map<std::string, const StoredSnapshot*> best;  // per run id
    for (const StoredSnapshot& e : entries_) {
      if (!e.has_eval) continue;
      const StoredSnapshot*& b = best[e.run_id];
      if (!b || BetterEval(e.eval, b->eval)) b = &e;
    }
    for (const auto& [run, e] : best) keep.insert(e->id);
  }
  std::vector<uint64_t> removed;
  std::vector<StoredSnapshot> kept;
  for (StoredSnapshot& e : entries_) {
    if (e.pinned || keep.count(e.id)) {
      kept.push_back(std::move(e));
      continue;
    }
    removed.push_back(e.id);
    doomed->push_back(e.sha256);
  }
  entries_ = std::move(kept);
  return removed;
}

void SnapshotStore::DeleteBlobLocked(const std::string& sha256) {
  cache_.erase(sha256);
  if (leases_.count(sha256)) {
    pending_delete_.insert(sha256);  // the last lease deletes it
    return;
  }
  std::error_code ec;
  fs::remove(BlobPath(sha256), ec);
}

void SnapshotStore::Release(const std::string& sha256) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = leases_.find(sha256);
  if (it == leases_.end() || --it->second > 0) return;
  leases_.erase(it);
  if (pending_delete_.erase(sha256)) {
    std::error_code ec;
    fs::remove(BlobPath(sha256), ec);
  }
}

std::optional<size_t> SnapshotStore::FindLocked(const std::string& id) const {
  if (entries_.empty()) return std::nullopt;
  if (id == "latest") return entries_.size() - 1;
  if (id == "best") {
    std::optional<size_t> b;
    for (size_t k = 0; k < entries_.size(); ++k)
      if (entries_[k].has_eval && (!b || BetterEval(entries_[k].eval, entries_[*b].eval))) b = k;
    return b;
  }
  if (id.size() == 64) {
    for (size_t k = 0; k < entries_.size(); ++k)
      if (entries_[k].sha256 == id) return k;
    return std::nullopt;
  }
  const uint64_t want = std::stoull(id);
  const auto it = std::lower_bound(entries_.begin(), entries_.end(), want,
                                   [](const StoredSnapshot& e, uint64_t v) { return e.id < v; });
  if (it == entries_.end() || it->id != want) return std::nullopt;
  return size_t(it - entries_.begin());
}

std::optional<StoredSnapshot> SnapshotStore::Find(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto k = FindLocked(id);
  if (!k) return std::nullopt;
  return entries_[*k];
}

std::shared_ptr<SnapshotLease> SnapshotStore::Lease(const std::string& id) {
  std::unique_lock<std::mutex> lock(mu_);
  const auto k = FindLocked(id);
  if (!k) return nullptr;
  const StoredSnapshot meta = entries_[*k];
  ++leases_[meta.sha256];
  auto cached = cache_.find(meta.sha256);
  std::shared_ptr<const std::string> bytes;
  if (cached != cache_.end()) {
    bytes = cached->second;
  } else {
    // The lease already stops retention from deleting the file while it is read.
    lock.unlock();
    try {
      bytes = std::make_shared<const std::string>(
          ReadFileBounded(BlobPath(meta.sha256), kMaxSnapshotBytes));
    } catch (...) {
      Release(meta.sha256);
      throw;
    }
    lock.lock();
    size_t total = bytes->size();
    for (const auto& [sha, b] : cache_) total += b->size();
    if (total > kMaxCacheBytes) cache_.clear();
    if (!pending_delete_.count(meta.sha256)) cache_[meta.sha256] = bytes;
  }
  return std::shared_ptr<SnapshotLease>(new SnapshotLease(this, meta, std::move(bytes)));
}

std::vector<StoredSnapshot> SnapshotStore::List(size_t offset, size_t limit) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<StoredSnapshot> out;
  for (size_t k = offset; k < entries_.size() && out.size() < limit; ++k)
    out.push_back(entries_[entries_.size() - 1 - k]);
  return out;
}

size_t SnapshotStore::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return entries_.size();
}

bool SnapshotStore::SetPinned(const std::string& id, bool pinned) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto k = FindLocked(id);
  if (!k) return false;
  if (entries_[*k].pinned == pinned) return true;
  entries_[*k].pinned = pinned;
  std::vector<std::string> doomed;
  if (!pinned) ApplyRetentionLocked(&doomed);
  WriteIndexLocked();
  for (const std::string& sha : doomed) DeleteBlobLocked(sha);
  return true;
}

size_t SnapshotStore::PendingDeletes() const {
  std::lock_guard<std::mutex> lock(mu_);
  return pending_delete_.size();
}

}  // namespace ddq
