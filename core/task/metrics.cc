#include "core/task/metrics.h"

#include <stdexcept>
#include <string>

#include "snapshot.pb.h"

namespace ddq {

const std::vector<EvalMetricField>& EvalMetricFields() {
  static const std::vector<EvalMetricField> fields = {
      {"achievement_rate", &EvalMetrics::achievement_rate,
       [](const EpisodeStats& e) { return e.achieved ? 1.0 : 0.0; },
       "fraction of episodes with every target held by a distinct robot at the end"},
      {"agent_collisions", &EvalMetrics::agent_collisions,
       [](const EpisodeStats& e) { return double(e.agent_collisions); },
       "robot-robot contacts begun per episode"},
      {"object_collisions", &EvalMetrics::object_collisions,
       [](const EpisodeStats& e) { return double(e.object_collisions); },
       "robot-box contacts begun per episode"},
      {"obstacle_collisions", &EvalMetrics::obstacle_collisions,
       [](const EpisodeStats& e) { return double(e.obstacle_collisions); },
       "robot-obstacle contacts begun per episode"},
      {"wall_collisions", &EvalMetrics::wall_collisions,
       [](const EpisodeStats& e) { return double(e.wall_collisions); },
       "robot-wall contacts begun per episode"},
      {"mean_reward", &EvalMetrics::mean_reward,
       [](const EpisodeStats& e) { return e.total_reward; },
       "total reward per episode, 3 robots x episode_steps (the paper's Fig. 13 value)"},
      {"mean_final_distance", &EvalMetrics::mean_final_distance,
       [](const EpisodeStats& e) { return double(e.final_distance); },
       "metres: the robots' summed distance to their targets at the end, least-cost assignment"},
  };
  return fields;
}

bool BetterEval(const EvalMetrics& a, const EvalMetrics& b) {
  return a.achievement_rate > b.achievement_rate ||
         (a.achievement_rate == b.achievement_rate && a.mean_reward > b.mean_reward);
}

namespace {
// The pb::EvalMetrics field of each metric, by name (EvalMetricFields()).
const google::protobuf::FieldDescriptor* ProtoField(const EvalMetricField& f) {
  const auto* fd = pb::EvalMetrics::descriptor()->FindFieldByName(f.name);
  if (!fd || fd->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE)
    throw std::logic_error(std::string("pb::EvalMetrics has no double field ") + f.name);
  return fd;
}
}  // namespace

void EvalToProto(const EvalMetrics& e, pb::EvalMetrics* out) {
  out->set_episodes(e.episodes);
  const auto* refl = out->GetReflection();
  for (const EvalMetricField& f : EvalMetricFields())
    refl->SetDouble(out, ProtoField(f), e.*f.field);
}

EvalMetrics EvalFromProto(const pb::EvalMetrics& p) {
  EvalMetrics e;
  e.episodes = int(p.episodes());
  const auto* refl = p.GetReflection();
  for (const EvalMetricField& f : EvalMetricFields())
    e.*f.field = refl->GetDouble(p, ProtoField(f));
  return e;
}

}  // namespace ddq
