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
  if (dir_.empty() || !std::filesystem::exists(dir_)) return std::nullopt;
  auto loaded = LoadLatestGoodCheckpoint(dir_, kCheckpointKind);
  if (!loaded) return std::nullopt;
  for (const std::string& s : loaded->skipped) log("skipped bad checkpoint " + s);
  if (!c->ParseFromString(loaded->payload))
    throw SnapshotError(loaded->path, "checkpoint payload does not parse");
  return loaded->path;
}

}  // namespace ddq
