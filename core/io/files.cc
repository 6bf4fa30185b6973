#include "core/io/files.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <filesystem>
#include <system_error>

namespace ddq {
namespace {

namespace fs = std::filesystem;

// Closes a descriptor and, unless released, removes the temporary file it was writing.
class TempFile {
 public:
  TempFile(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  int fd() const { return fd_; }
  // Closes the descriptor; returns 0 or an errno.
  int Close() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc == 0 ? 0 : errno;
  }
  void Release() { path_.clear(); }  // renamed into place: nothing to clean up

 private:
  std::string path_;
  int fd_;
};

// Writes all of `data`; returns 0 or an errno.
int WriteAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    data.remove_prefix(size_t(n));
  }
  return 0;
}

}  // namespace

std::string ErrnoText(int err) { return std::error_code(err, std::generic_category()).message(); }

Sha256Digest WriteFileAtomic(const std::string& path, std::initializer_list<std::string_view> parts,
                             unsigned mode) {
  // The sequence number keeps two threads writing the same path from sharing a temporary. No
  // O_EXCL: a leftover with our name is from a dead process that had our pid (containers reuse
  // small pids), and must not block the write.
  static std::atomic<uint64_t> sequence{0};
  const std::string tmp =
      path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(sequence++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) {
    throw SnapshotError(path, "cannot create temporary file '" + tmp + "': " + ErrnoText(errno));
  }
  TempFile file(tmp, fd);
  Sha256Hasher whole;
  for (std::string_view part : parts) {
    whole.Update(part);
    if (const int err = WriteAll(file.fd(), part))
      throw SnapshotError(path, "cannot write temporary file '" + tmp + "': " + ErrnoText(err));
  }
  if (::fsync(file.fd()) != 0)
    throw SnapshotError(path, "cannot fsync temporary file '" + tmp + "': " + ErrnoText(errno));
  if (const int err = file.Close())
    throw SnapshotError(path, "cannot close temporary file '" + tmp + "': " + ErrnoText(err));
  if (::rename(tmp.c_str(), path.c_str()) != 0)
    throw SnapshotError(path, "cannot rename '" + tmp + "' into place: " + ErrnoText(errno));
  file.Release();

  // The rename is durable only once the directory entry is.
  const fs::path parent = fs::path(path).parent_path();
  const std::string dir = parent.empty() ? std::string(".") : parent.string();
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) {
    throw SnapshotError(
        path, "written, but cannot open directory '" + dir + "' to fsync it: " + ErrnoText(errno));
  }
  const int rc = ::fsync(dfd);
  const int err = errno;
  ::close(dfd);
  // Some file systems cannot fsync a directory (EINVAL); there is nothing more to do there.
  if (rc != 0 && err != EINVAL) {
    throw SnapshotError(path,
                        "written, but fsync of directory '" + dir + "' failed: " + ErrnoText(err));
  }
  return whole.Final();
}

std::string ReadFileBounded(const std::string& path, uint64_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw SnapshotError(path, "cannot open: " + ErrnoText(errno));
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st;
  if (::fstat(fd, &st) != 0) throw SnapshotError(path, "cannot stat: " + ErrnoText(errno));
  if (!S_ISREG(st.st_mode)) throw SnapshotError(path, "not a regular file");
  if (uint64_t(st.st_size) > max_bytes)
    throw SnapshotError(path, "larger than " + std::to_string(max_bytes) + " bytes (" +
                                  std::to_string(st.st_size) + ")");
  std::string bytes;
  bytes.resize(size_t(st.st_size));
  size_t got = 0;
  while (true) {
    if (got == bytes.size()) bytes.resize(bytes.size() + 4096);  // the file may have grown
    const ssize_t n = ::read(fd, bytes.data() + got, bytes.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw SnapshotError(path, "cannot read: " + ErrnoText(errno));
    }
    if (n == 0) break;
    got += size_t(n);
    if (got > max_bytes)
      throw SnapshotError(path, "larger than " + std::to_string(max_bytes) + " bytes");
  }
  bytes.resize(got);
  return bytes;
}

DirLock::DirLock(const std::string& dir) {
  if (dir.empty()) return;  // no folder, nothing to share
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::string path = dir + "/.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw SnapshotError(path, "cannot open the run folder's lock: " + ErrnoText(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
    ::close(fd_);
    fd_ = -1;
    const std::string holder = n > 0 ? std::string(buf, size_t(n)) : std::string("?");
    if (err == EWOULDBLOCK)
      throw SnapshotError(dir, "in use by another run (pid " + holder.substr(0, holder.find('\n')) +
                                   " holds " + path + "); give each run its own --out");
    throw SnapshotError(path, "cannot lock: " + ErrnoText(err));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] const ssize_t w = ::pwrite(fd_, pid.data(), pid.size(), 0);
  }
}

DirLock::~DirLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

}  // namespace ddq
