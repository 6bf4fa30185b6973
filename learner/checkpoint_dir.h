// A run's folder of rotating checkpoints (docs/SERVICE.md): the synchronous trainer and the service
// learner both save and resume through it.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "checkpoint.pb.h"

namespace ddq {

class CheckpointDir {
 public:
  // `dir` empty = no checkpoints (Save does nothing, LoadNewest finds none). Keeps the newest
  // `keep` files.
  CheckpointDir(std::string dir, int keep) : dir_(std::move(dir)), keep_(keep) {}

  // Writes dir/ckpt-<index>.ddq atomically, then prunes to the newest `keep`. Throws
  // SnapshotError when the checkpoint cannot be serialized or written.
  void Save(const pb::Checkpoint& c, uint64_t index) const;
  // The newest good checkpoint, parsed into *c: a good envelope whose payload parses and, when
  // `restore` is given, restores. `restore` is tried newest first; one that throws
  // SnapshotError (a payload written wrong) is skipped for the one before it, while any other
  // error (a ConfigError: the config differs) goes to the caller. `log` hears of every newer
  // file that was refused. Nullopt when the directory holds no checkpoint at all; throws
  // SnapshotError, naming every file and why, when it holds some and none is usable (a resume
  // must not silently start over where its checkpoints are).
  std::optional<std::string> LoadNewest(
      const std::function<void(const std::string&)>& log, pb::Checkpoint* c,
      const std::function<void(const pb::Checkpoint&)>& restore = {}) const;

  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  int keep_;
};

}  // namespace ddq
