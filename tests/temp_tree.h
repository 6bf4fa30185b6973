// Directories a test owns: <tmp>/ddqtest_<tag>_<pid>. Each is recorded the moment it is made and
// removed when the test process ends, whatever the outcome (a failed ASSERT returns from the
// test body, so a remove_all at its end never runs). A process killed outright cannot clean up;
// tests/sweep.sh removes the directories whose <pid> is no longer running. DDQ_KEEP_TEST_DIRS=1
// keeps them, for a look after a failure.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

namespace ddq::testing {

class OwnedDirs {
 public:
  static OwnedDirs& Get() {
    static OwnedDirs dirs;
    return dirs;
  }
  void Add(const std::string& d) {
    std::lock_guard<std::mutex> lock(mu_);
    dirs_.push_back(d);
  }
  ~OwnedDirs() {
    const char* keep = std::getenv("DDQ_KEEP_TEST_DIRS");
    if (keep && std::string(keep) == "1") return;
    std::error_code ec;
    for (const std::string& d : dirs_) std::filesystem::remove_all(d, ec);
  }

 private:
  std::mutex mu_;
  std::vector<std::string> dirs_;
};

// An empty directory of this process's own, <tmp>/ddqtest_<tag>_<pid> (emptied if an earlier
// run left it), removed when the process ends.
inline std::string OwnedDir(const std::string& tag) {
  namespace fs = std::filesystem;
  const std::string d =
      (fs::temp_directory_path() / ("ddqtest_" + tag + "_" + std::to_string(getpid()))).string();
  OwnedDirs::Get().Add(d);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A directory for one scope: OwnedDir's, removed when the scope ends too.
class TempTree {
 public:
  explicit TempTree(const std::string& tag) : path_(OwnedDir(tag)) {}
  ~TempTree() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempTree(const TempTree&) = delete;
  TempTree& operator=(const TempTree&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// One OwnedDir for the whole process ("scratch"), made on first use: for a test's files whose
// names are fixed, so that two test processes never share one.
inline const std::string& ScratchDir() {
  static const std::string d = OwnedDir("scratch");
  return d;
}

}  // namespace ddq::testing
