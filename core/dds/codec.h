// The one encode/decode between the role types (core/roles/experience.h) and the training
// topics' wire types (idl/training.idl). A decoded batch is only as good as the sample it came
// from: validate with CheckTransitionBatch (core/dds/wire_check.h) first.
#pragma once

#include "core/roles/experience.h"
#include "training.h"

namespace ddq {

// `out` is emptied and refilled; its sequences keep their capacity.
void EncodeBatch(const ExperienceBatch& in, wire::TransitionBatch* out);
void DecodeBatch(const wire::TransitionBatch& in, ExperienceBatch* out);

void EncodeEpisode(const EpisodeReport& in, wire::EpisodeStats* out);
// Only the fields the wire carries: seed, steps and the obstacle/wall counts are left at 0.
void DecodeEpisode(const wire::EpisodeStats& in, EpisodeReport* out);

}  // namespace ddq
