// fuzz_checkpoint: the resume path of a training run: a checkpoint file's envelope
// (ParseEnvelope, kind "checkpoint"), the payload as pb::Checkpoint, then
// SyncTrainer::RestoreCheckpoint (the run-definition check, the agent's networks, optimisers,
// RNG streams and replay, the arenas' episode counters, the curves) into a trainer of the small
// run (fuzz_common.h), and, when that is accepted, a few training steps on what was restored
// (acting, replay inserts and samples, Q and model updates) and the checkpoint they would
// write, so a restored state that passes the checks but cannot be trained on shows up too.
// Input: a mode byte (fuzz_common.h FileMode), then the file or the payload.
//
// One trainer lives across inputs (building one per input would cost most of the time). A
// refused checkpoint may leave it partly restored; every accepted one overwrites all of it.
#include <google/protobuf/stubs/logging.h>
#include <spdlog/spdlog.h>

#include <memory>

#include "core/io/snapshot_io.h"
#include "learner/trainer.h"
#include "tests/fuzz/fuzz_common.h"

// Protobuf logs every string field that is not UTF-8; at thousands of inputs a second that is
// most of the time. The parse result is what the target checks.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  spdlog::set_level(spdlog::level::off);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ddq;
  static const std::unique_ptr<SyncTrainer> trainer =
      std::make_unique<SyncTrainer>(fuzz::SmallRunConfig(), "");
  if (size < 1) return 0;
  std::string bytes = fuzz::Bytes(data + 1, size - 1);
  try {
    const std::string payload =
        (data[0] & 1) == fuzz::kPayload ? bytes : ParseEnvelope(bytes, kCheckpointKind, "fuzz");
    pb::Checkpoint c;
    if (!c.ParseFromString(payload)) return 0;
    trainer->RestoreCheckpoint(c);
  } catch (const SnapshotError&) {
    return 0;
  } catch (const ConfigError&) {
    return 0;
  }
  // Accepted: the run goes on from here.
  for (int k = 0; k < 8; ++k) trainer->Step();
  (void)trainer->MakeCheckpoint();
  return 0;
}
