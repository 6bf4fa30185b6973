#include "deploy/cli.h"

#include <iostream>

#include "core/sim/layout_file.h"
#include "model_server/client.h"
#include "model_server/store.h"

namespace ddq::cli {

void AddConfigOptions(CLI::App* app, ConfigOptions* o) {
  app->add_option("--config", o->config_file, "YAML config file (see configs/)");
  app->add_option("--set", o->sets, "override one key, e.g. --set arena.max_speed=0.25")
      ->take_all();
  app->add_flag("--json", o->json, "print one JSON object on stdout");
}

DdqConfig Load(const ConfigOptions& o) { return LoadConfig(o.config_file, o.sets); }

LoadedPolicy LoadPolicyArg(const std::string& file_or_url, const std::string& token_file) {
  if (!IsServerUrl(file_or_url)) return LoadPolicy(file_or_url);
  const auto [server, id] = SplitSnapshotUrl(file_or_url);
  if (!ValidSnapshotId(id))
    throw ConfigError("'" + file_or_url +
                      "': the snapshot id must be latest, best, a store id or a sha256");
  ClientOptions o;
  if (!token_file.empty()) o.token = ReadTokenFile(token_file);
  ModelClient client(server, o);
  return ParsePolicy(client.Fetch(id), server + "/v1/snapshots/" + id);
}

nlohmann::json ToJson(const EvalMetrics& m) {
  nlohmann::json j = {{"episodes", m.episodes}};
  for (const EvalMetricField& f : EvalMetricFields()) j[f.name] = m.*f.field;
  return j;
}

nlohmann::json EvaluateOnLayouts(const ArenaDef& def, Controller& controller,
                                 const std::string& layout_file, int episodes,
                                 std::vector<EpisodeStats>* all) {
  std::vector<EpisodeStats> every;
  nlohmann::json per_layout = nlohmann::json::object();
  for (const NamedLayout& l : LoadLayouts(def, layout_file)) {
    const std::vector<EpisodeStats> eps = LayoutEpisodes(def, controller, l.layout, episodes);
    per_layout[l.name] = ToJson(Summarise(eps));
    every.insert(every.end(), eps.begin(), eps.end());
  }
  nlohmann::json j = ToJson(Summarise(every));
  j["layout_file"] = layout_file;
  j["layouts"] = per_layout;
  if (all) *all = std::move(every);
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
