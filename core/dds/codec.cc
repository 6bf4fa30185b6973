#include "core/dds/codec.h"

#include "core/dds/wire_check.h"

namespace ddq {

void EncodeBatch(const ExperienceBatch& in, wire::TransitionBatch* out) {
  out->actor_id(in.actor_id);
  out->batch_seq(in.sequence);
  out->policy_version(in.policy_version);
  out->count(in.count());
  out->obs().assign(in.obs.begin(), in.obs.end());
  out->next_obs().assign(in.next_obs.begin(), in.next_obs.end());
  out->action().assign(in.action.begin(), in.action.end());
  out->reward().assign(in.reward.begin(), in.reward.end());
  out->terminal().assign(in.terminal.begin(), in.terminal.end());
  out->rects().clear();
  for (const StaticRectSet& l : in.layouts) AppendRects(l.data(), int(l.size()), &out->rects());
  out->layout().assign(in.layout.begin(), in.layout.end());
}

void DecodeBatch(const wire::TransitionBatch& in, ExperienceBatch* out) {
  out->actor_id = in.actor_id();
  out->sequence = in.batch_seq();
  out->policy_version = in.policy_version();
  out->obs.assign(in.obs().begin(), in.obs().end());
  out->next_obs.assign(in.next_obs().begin(), in.next_obs().end());
  out->action.assign(in.action().begin(), in.action().end());
  out->reward.assign(in.reward().begin(), in.reward().end());
  out->terminal.assign(in.terminal().begin(), in.terminal().end());
  const size_t per_layout = size_t(kNumBoxes + kMaxObstacles);
  const size_t layouts = in.rects().size() / (per_layout * kRectFloats);
  out->layouts.resize(layouts);
  for (size_t l = 0; l < layouts; ++l)
    for (size_t r = 0; r < per_layout; ++r)
      out->layouts[l][r] = RectAt(in.rects(), l * per_layout + r);
  out->layout.assign(in.layout().begin(), in.layout().end());
}

void EncodeEpisode(const EpisodeReport& in, wire::EpisodeStats* out) {
  out->actor_id(in.actor_id);
  out->arena_id(in.arena_id);
  out->episode(in.episode);
  out->policy_version(in.policy_version);
  out->total_reward(float(in.stats.total_reward));
  out->achieved(in.stats.achieved);
  out->agent_collisions(uint32_t(in.stats.agent_collisions));
  out->object_collisions(uint32_t(in.stats.object_collisions));
  out->epsilon(float(in.epsilon));
}

void DecodeEpisode(const wire::EpisodeStats& in, EpisodeReport* out) {
  *out = EpisodeReport{};
  out->actor_id = in.actor_id();
  out->arena_id = in.arena_id();
  out->episode = in.episode();
  out->policy_version = in.policy_version();
  out->epsilon = in.epsilon();
  out->stats.total_reward = in.total_reward();
  out->stats.achieved = in.achieved();
  out->stats.agent_collisions = int(in.agent_collisions());
  out->stats.object_collisions = int(in.object_collisions());
}

}  // namespace ddq
