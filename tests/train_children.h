// A `ddq train` run's children as a test finds and kills them: by their command lines, which
// name the run folder (tests/supervision_test.cc, tests/soak_test.cc).
#pragma once

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "tests/proc_util.h"

namespace ddq::testing {

namespace fs = std::filesystem;

// The pids of this host whose command line (its arguments joined by spaces) `pattern`, an
// ECMAScript regular expression, is found in; never this process's own.
inline std::vector<pid_t> Pgrep(const std::string& pattern) {
  const std::regex re(pattern);
  return PidsWhoseCommandLine([&](const std::string& cmd) { return std::regex_search(cmd, re); });
}

inline std::vector<std::string> Train(const std::string& out, int domain, int episodes,
                                      const std::vector<std::string>& more = {}) {
  std::vector<std::string> a = {DdqBinary(),
                                "train",
                                "--out",
                                out,
                                "--json",
                                "--set",
                                "dds.domain=" + std::to_string(domain),
                                "--set",
                                "train.episodes=" + std::to_string(episodes),
                                "--set",
                                "train.progress_seconds=1",
                                "--set",
                                "service.restart_backoff_seconds=0.2"};
  for (const std::string& s : more) a.insert(a.end(), {"--set", s});
  return a;
}

// What the command line of each of a run's children holds.
inline std::map<std::string, std::string> ChildPatterns(const std::string& out) {
  const std::string launch = "--config " + out + "/launch.yaml";
  return {{"learner", "ddq learner " + launch},
          {"actor 0", "ddq actor " + launch + ".* --id 0 "},
          {"actor 1", "ddq actor " + launch + ".* --id 1 "},
          {"model server", "ddq serve --store " + out + "/store"}};
}

// Waits (up to `seconds`) until every child of the run at `out` is running once.
inline bool AllChildrenUp(const std::string& out, Proc& train, double seconds) {
  for (int k = 0; k < int(seconds * 10) && train.running(); ++k) {
    bool all = true;
    for (const auto& [name, pattern] : ChildPatterns(out)) all &= Pgrep(pattern).size() == 1;
    if (all) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

inline nlohmann::json Summary(const Proc& p) {
  try {
    return nlohmann::json::parse(p.out());
  } catch (const std::exception&) {
    return nlohmann::json::object();
  }
}

// The episodes of the store's snapshots, in the order listed.
inline std::vector<uint64_t> StoredEpisodes(const std::string& out) {
  std::vector<uint64_t> e;
  const auto j = nlohmann::json::parse(ReadFile(out + "/store/index.json"));
  for (const auto& s : j.at("snapshots")) e.push_back(s.at("episode").get<uint64_t>());
  return e;
}

}  // namespace ddq::testing
