// The training topics' generated types (training.idl), declared for headers that only name them
// in a signature; a file that reads or writes one includes "training.h" (the type) or
// "trainingPubSubTypes.h" (its DDS type support) itself.
#pragma once

#include <cstdint>

namespace ddq::wire {

class TransitionBatch;
class Weights;
class EpisodeStats;
class LearnerStatus;
enum LearnerState : uint32_t;

}  // namespace ddq::wire
