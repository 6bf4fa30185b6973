// A run's folder of rotating checkpoints (DESIGN §7): the synchronous trainer and the service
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
  // The newest good checkpoint (a good envelope whose payload parses), parsed into *c; its
  // path, or nullopt when there is none. `log` hears of every newer file that was refused.
  std::optional<std::string> LoadNewest(const std::function<void(const std::string&)>& log,
                                        pb::Checkpoint* c) const;

  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  int keep_;
};

}  // namespace ddq
