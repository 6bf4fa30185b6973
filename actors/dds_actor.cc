#include "actors/dds_actor.h"

#include "core/dds/roles_dds.h"
#include "core/policy/q_policy.h"

namespace ddq {

struct DdsActor::Impl {
  Impl(const DdqConfig& c, int id, int n)
      : rng(MixSeed(c.run.seed, 0xE951u, uint64_t(id))),
        participant(c.dds, "ddq-actor-" + std::to_string(id)),
        weights(participant, QLayerSizes(c.learner, c.arena.NumActions()),
                "actor " + std::to_string(id), c.service),
        sink(participant, c.service.history_depth, weights.pin(), c.service.group_member),
        actor(c,
              ActorSetup{id, n, ActorArenaSeed(c, id), c.service.batch_steps,
                         [c, id, n](uint64_t global) { return ActorEpsilon(c, id, n, global); }},
              weights, sink, rng) {}

  Rng rng;
  dds::Participant participant;
  DdsWeightSource weights;
  DdsExperienceSink sink;
  Actor actor;
};

DdsActor::DdsActor(const DdqConfig& cfg, int id, int num_actors)
    : impl_(std::make_unique<Impl>(cfg, id, num_actors)) {}

DdsActor::~DdsActor() = default;

void DdsActor::Run(const std::atomic<bool>* stop, uint64_t max_steps,
                   const std::function<void(const ActorCounters&)>& progress) {
  impl_->actor.Run(stop ? stop : &stop_, max_steps, progress);
}

const ActorCounters& DdsActor::counters() const { return impl_->actor.counters(); }

}  // namespace ddq
