#include "core/version/version.h"

#include "ddq_git.h"

namespace ddq {

const char* Version() { return DDQ_VERSION; }
const char* GitHash() { return DDQ_GIT_HASH; }
std::string VersionString() {
  return std::string("ddq ").append(Version()).append(" (git ").append(GitHash()).append(")");
}

}  // namespace ddq
