// fuzz_yaml: the YAML that reaches the program from files and command lines. Input: a mode byte
// (fuzz_common.h YamlMode, modulo 3), then the text:
//   layouts  ParseLayouts against the default arena (`--layout FILE`)
//   config   LoadConfigText (`--config FILE`), LoadStoredConfig (a snapshot's or a checkpoint's
//            embedded config) and ConfigEntries on the same text
//   sets     each line as one `--set section.key=value` over the defaults
// Every refusal must be a ConfigError. An accepted config must survive its own resolved dump:
// ConfigToYaml, loaded again, gives the same dump (a run's config.yaml and a checkpoint's stored
// config are compared that way on resume).
#include <sstream>

#include "core/config/arena_def.h"
#include "core/config/config.h"
#include "core/config/run_config.h"
#include "core/sim/layout_file.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

void RoundTrip(const ddq::DdqConfig& cfg) {
  const std::string dump = ddq::ConfigToYaml(cfg);
  if (ddq::ConfigToYaml(ddq::LoadConfigText(dump, "dump")) != dump) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ddq;
  if (size < 1) return 0;
  const std::string text = fuzz::Bytes(data + 1, size - 1);
  switch (data[0] % 3) {
    case fuzz::kLayoutYaml: {
      static const ArenaDef arena = DefaultArenaDef();
      try {
        (void)ParseLayouts(arena, text, "fuzz", "fuzz");
      } catch (const ConfigError&) {
      }
      break;
    }
    case fuzz::kConfigYaml: {
      try {
        RoundTrip(LoadConfigText(text, "fuzz"));
      } catch (const ConfigError&) {
      }
      try {
        RoundTrip(LoadStoredConfig(text, "fuzz"));
      } catch (const ConfigError&) {
      }
      try {
        (void)ConfigEntries(text);
      } catch (const ConfigError&) {
      }
      break;
    }
    default: {
      std::vector<std::string> sets;
      std::istringstream lines(text);
      for (std::string line; std::getline(lines, line) && sets.size() < 16;) sets.push_back(line);
      try {
        RoundTrip(LoadConfigText("", "fuzz", sets));
      } catch (const ConfigError&) {
      }
      break;
    }
  }
  return 0;
}
