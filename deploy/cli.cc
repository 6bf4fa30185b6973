#include "deploy/cli.h"

#include <iostream>

namespace ddq::cli {

void AddConfigOptions(CLI::App* app, ConfigOptions* o) {
  app->add_option("--config", o->config_file, "YAML config file (see configs/)");
  app->add_option("--set", o->sets, "override one key, e.g. --set arena.max_speed=0.25")
      ->take_all();
  app->add_flag("--json", o->json, "print one JSON object on stdout");
}

DdqConfig Load(const ConfigOptions& o) { return LoadConfig(o.config_file, o.sets); }

nlohmann::json ToJson(const EvalMetrics& m) {
  nlohmann::json j = {{"episodes", m.episodes}};
  for (const EvalMetricField& f : EvalMetricFields()) j[f.name] = m.*f.field;
  return j;
}

void PrintMetrics(const nlohmann::json& j, bool json) {
  if (json) {
    std::cout << j.dump() << std::endl;
    return;
  }
  for (const auto& [k, v] : j.items()) std::cout << k << ": " << v.dump() << "\n";
  std::cout.flush();
}

}  // namespace ddq::cli
