// The on-disk envelope for snapshot and checkpoint files (docs/SERVICE.md): a pb::SnapshotFile
// holding a magic string, the kind of payload, the payload bytes and their SHA-256. Files are
// written atomically (temporary file, fsync, rename, fsync of the directory) and verified on every
// read, so a reader refuses a truncated, corrupted or wrongly shaped file with a message that names
// it and what is wrong, and a trainer can fall back to the previous good checkpoint.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/io/files.h"
#include "core/io/sha256.h"
#include "snapshot.pb.h"

namespace ddq {

inline constexpr char kSnapshotMagic[] = "ddq-snapshot";
inline constexpr char kSnapshotKind[] = "snapshot";
inline constexpr char kCheckpointKind[] = "checkpoint";

// --- The envelope ---

// The serialized pb::SnapshotFile for `payload`. `kind` must not be empty
// (std::invalid_argument); a payload over protobuf's 2 GiB limit throws SnapshotError.
std::string BuildEnvelope(const std::string& kind, const std::string& payload);

// Verifies `bytes` (magic, checksum, kind) and returns the payload; throws SnapshotError naming
// `origin` with the reason: "truncated ...", "corrupt ...", "not a ddq snapshot ...",
// "checksum mismatch ...", "wrong kind ...".
std::string ParseEnvelope(const std::string& bytes, const std::string& expected_kind,
                          const std::string& origin);

// Writes the envelope to `path` atomically: to a temporary "<path>.tmp.<pid>.<n>" in the same
// directory, fsync, rename over `path`, fsync of the directory. On failure throws SnapshotError
// naming the path, removes the temporary, and leaves whatever was at `path` untouched. Returns
// the SHA-256 of the whole file as written.
Sha256Digest WriteEnvelope(const std::string& path, const std::string& kind,
                           const std::string& payload);

// Reads and verifies `path` (see ParseEnvelope); returns the payload.
std::string ReadEnvelope(const std::string& path, const std::string& expected_kind);

// --- Snapshots (kind "snapshot") ---

// Writes the snapshot envelope atomically, then "<path>.sha256" in sha256sum's format (the
// digest of the whole file), so `sha256sum -c <path>.sha256` checks a copy or a download.
void WriteSnapshot(const std::string& path, const pb::Snapshot& snapshot);
// Verifies the envelope and parses the payload. Tensor shapes are the caller's to check, with
// CheckTensors, since only the caller knows the network it expects.
pb::Snapshot ReadSnapshot(const std::string& path);
// The same over envelope bytes held in memory (e.g. an HTTP download named by `origin`).
pb::Snapshot ParseSnapshot(const std::string& envelope_bytes, const std::string& origin);

struct LayerShape {
  std::string name;  // e.g. "q.0.weight"
  std::vector<int64_t> shape;
};

// Refuses (SnapshotError naming `origin`, e.g. "run/snap.ddq q_network") tensors that do not
// match `want` exactly, in order: a missing, extra, renamed, duplicated or reordered layer, a
// wrong shape, a data size other than the product of the shape, or a NaN/Inf value.
void CheckTensors(const google::protobuf::RepeatedPtrField<pb::Tensor>& got,
                  const std::vector<LayerShape>& want, const std::string& origin);

// --- Rotating checkpoints: dir/ckpt-<index, 9+ digits>.ddq ---

std::string CheckpointPath(const std::string& dir, uint64_t index);

// Checkpoint files in `dir` (names exactly as CheckpointPath makes them; temporaries and other
// files are ignored), newest (highest index) first. A missing directory has none; any other
// error reading it throws SnapshotError.
std::vector<std::string> ListCheckpoints(const std::string& dir);

struct LoadedCheckpoint {
  std::string path;
  std::string payload;
  std::vector<std::string> skipped;  // "path: reason" for each newer file that was refused
};

// Why a payload that passed its envelope's checks is still unusable ("" when it is usable).
using PayloadCheck = std::function<std::string(const std::string& payload)>;

// The newest checkpoint in `dir` that passes ReadEnvelope(path, kind) and, when given,
// `check` (a payload of another version, say, that does not parse), or nullopt if none does
// (including when `dir` is missing or empty); then, if `all_skipped` is given, it receives the
// "path: reason" of every refused file, so the caller can say why nothing was loaded.
std::optional<LoadedCheckpoint> LoadLatestGoodCheckpoint(
    const std::string& dir, const std::string& kind,
    std::vector<std::string>* all_skipped = nullptr, const PayloadCheck& check = {});

// Deletes all but the newest `keep` (>= 0) checkpoint files in `dir`. It does not read them:
// call it right after writing a new checkpoint, which is then known to be good.
void PruneCheckpoints(const std::string& dir, int keep);

}  // namespace ddq
