// Durable files: whole-file atomic writes (temporary, fsync, rename, fsync of the directory) and
// bounded reads. Snapshots, checkpoints, the model server's index and ONNX exports all go through
// here, so a crash at any point leaves either the old file or the new one, never a torn one.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/io/sha256.h"

namespace ddq {

// Any refused or failed read or write. what() is "<origin>: <reason>", where origin is the file
// path (or whatever the caller named the bytes, e.g. a URL).
class SnapshotError : public std::runtime_error {
 public:
  SnapshotError(const std::string& origin, const std::string& reason)
      : std::runtime_error(origin + ": " + reason), origin_(origin), reason_(reason) {}

  const std::string& origin() const { return origin_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string origin_;
  std::string reason_;
};

// Writes the concatenation of `parts` to `path` atomically: to "<path>.tmp.<pid>.<n>" in the same
// directory, fsync, rename over `path`, fsync of the directory. On failure throws SnapshotError
// naming the path, removes the temporary, and leaves whatever was at `path` untouched. Returns the
// SHA-256 of the bytes written. `mode` is the new file's permission bits.
Sha256Digest WriteFileAtomic(const std::string& path, std::initializer_list<std::string_view> parts,
                             unsigned mode = 0644);

// The whole regular file at `path`; throws SnapshotError ("cannot open", "not a regular file",
// "larger than N bytes") naming it.
std::string ReadFileBounded(const std::string& path, uint64_t max_bytes);

// "No such file or directory" for an errno value.
std::string ErrnoText(int err);

// An exclusive lock on a run folder: flock on "<dir>/.lock" (created with `dir`), which holds the
// owner's pid. Held until destruction; the kernel drops it when the process dies, even by
// kill -9, so a crashed run never leaves a stale lock. Throws SnapshotError naming the folder
// and the pid that holds it when another process does. An empty `dir` locks nothing.
class DirLock {
 public:
  explicit DirLock(const std::string& dir);
  ~DirLock();
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace ddq
