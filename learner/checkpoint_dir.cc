#include "learner/checkpoint_dir.h"

#include <filesystem>

#include "core/io/snapshot_io.h"

namespace ddq {

void CheckpointDir::Save(const pb::Checkpoint& c, uint64_t index) const {
  if (dir_.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw SnapshotError(dir_, "cannot make the checkpoints folder: " + ec.message());
  const std::string path = CheckpointPath(dir_, index);
  std::string payload;
  if (!c.SerializeToString(&payload))
    throw SnapshotError(path, "cannot serialize the checkpoint (over protobuf's 2 GiB limit?)");
  WriteEnvelope(path, kCheckpointKind, payload);
  PruneCheckpoints(dir_, keep_);
}

std::optional<std::string> CheckpointDir::LoadNewest(
    const std::function<void(const std::string&)>& log, pb::Checkpoint* c,
    const std::function<void(const pb::Checkpoint&)>& restore) const {
  if (dir_.empty()) return std::nullopt;
  // Newest first. A file whose envelope is bad, whose payload passes the envelope's checksum
  // but does not parse as a checkpoint (written by another version, say), or that does not
  // restore, is skipped for the one before it.
  std::vector<std::string> skipped;
  const auto loaded = LoadLatestGoodCheckpoint(
      dir_, kCheckpointKind, &skipped, [c, &restore](const std::string& payload) -> std::string {
        if (!c->ParseFromString(payload)) return "the payload does not parse as a checkpoint";
        if (!restore) return "";
        try {
          restore(*c);
        } catch (const SnapshotError& e) {
          return std::string("it does not restore: ") + e.what();
        }
        return "";
      });
  for (const std::string& why : loaded ? loaded->skipped : skipped)
    log("skipped bad checkpoint " + why);
  if (loaded) return loaded->path;
  if (skipped.empty()) return std::nullopt;
  std::string all;
  for (const std::string& why : skipped) all += "; " + why;
  throw SnapshotError(dir_, "holds " + std::to_string(skipped.size()) +
                                " checkpoint(s) and none is usable" + all +
                                " (move them away to start over)");
}

}  // namespace ddq
