// The program's version and the git commit it was built from: `ddq --version`, and every
// snapshot's `producer`.
#pragma once

#include <string>

namespace ddq {

const char* Version();  // the project's version, "0.1.0"
const char* GitHash();  // "4e778c1a2b3c", with "-dirty" for uncommitted changes; "unknown"
// "ddq 0.1.0 (git 4e778c1a2b3c)"
std::string VersionString();

}  // namespace ddq
