#include "learner/checkpoint_dir.h"

#include <filesystem>

#include "core/io/snapshot_io.h"

namespace ddq {

void CheckpointDir::Save(const pb::Checkpoint& c, uint64_t index) const {
  if (dir_.empty()) return;
  std::filesystem::create_directories(dir_);
  const std::string path = CheckpointPath(dir_, index);
  std::string payload;
  if (!c.SerializeToString(&payload))
    throw SnapshotError(path, "cannot serialize the checkpoint (over protobuf's 2 GiB limit?)");
  WriteEnvelope(path, kCheckpointKind, payload);
  PruneCheckpoints(dir_, keep_);
}

std::optional<std::string> CheckpointDir::LoadNewest(
    const std::function<void(const std::string&)>& log, pb::Checkpoint* c) const {
  if (dir_.empty()) return std::nullopt;
  // Newest first. A file whose envelope is bad, or whose payload passes the envelope's checksum
  // but does not parse as a checkpoint (written by another version, say), is skipped for the
  // one before it.
  std::vector<std::string> skipped;
  const auto loaded = LoadLatestGoodCheckpoint(
      dir_, kCheckpointKind, &skipped, [c](const std::string& payload) -> std::string {
        return c->ParseFromString(payload) ? "" : "the payload does not parse as a checkpoint";
      });
  for (const std::string& why : loaded ? loaded->skipped : skipped)
    log("skipped bad checkpoint " + why);
  if (!loaded) return std::nullopt;
  return loaded->path;
}

}  // namespace ddq
