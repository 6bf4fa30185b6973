#include "learner/replay.h"

#include <cstring>
#include <stdexcept>

namespace ddq {

void Batch::Resize(int n) {
  obs.resize(size_t(n) * kObsDim);
  next_obs.resize(size_t(n) * kObsDim);
  action.resize(n);
  reward.resize(n);
  terminal.resize(n);
  index.resize(n);
}

ReplayBuffer::ReplayBuffer(int capacity)
    : capacity_(capacity),
      obs_(size_t(capacity) * kObsDim),
      next_obs_(size_t(capacity) * kObsDim),
      reward_(capacity),
      terminal_(capacity),
      action_(capacity),
      rects_(capacity) {
  if (capacity <= 0) throw std::invalid_argument("replay capacity must be positive");
}

void ReplayBuffer::Add(const float* obs, int action, float reward, const float* next_obs,
                       bool terminal, const StaticRectSet& rects) {
  const size_t k = size_t(next_);
  std::memcpy(&obs_[k * kObsDim], obs, kObsDim * sizeof(float));
  std::memcpy(&next_obs_[k * kObsDim], next_obs, kObsDim * sizeof(float));
  action_[k] = action;
  reward_[k] = reward;
  terminal_[k] = terminal ? 1.0f : 0.0f;
  rects_[k] = rects;
  next_ = (next_ + 1) % capacity_;
  if (size_ < capacity_) ++size_;
  ++added_;
}

void ReplayBuffer::AppendFrom(const ReplayBuffer& other) {
  const int first = other.size_ < other.capacity_ ? 0 : other.next_;
  for (int i = 0; i < other.size_; ++i) {
    const size_t k = size_t((first + i) % other.capacity_);
    Add(&other.obs_[k * kObsDim], other.action_[k], other.reward_[k], &other.next_obs_[k * kObsDim],
        other.terminal_[k] != 0.0f, other.rects_[k]);
  }
}

void ReplayBuffer::Sample(int n, Rng& rng, Batch* out) const {
  out->Resize(n);
  for (int i = 0; i < n; ++i) {
    const uint32_t k = rng.Below(uint32_t(size_));
    out->index[i] = k;
    std::memcpy(&out->obs[size_t(i) * kObsDim], &obs_[size_t(k) * kObsDim],
                kObsDim * sizeof(float));
    std::memcpy(&out->next_obs[size_t(i) * kObsDim], &next_obs_[size_t(k) * kObsDim],
                kObsDim * sizeof(float));
    out->action[i] = action_[k];
    out->reward[i] = reward_[k];
    out->terminal[i] = terminal_[k];
  }
}

void ReplayBuffer::SampleStates(int n, Rng& rng, std::vector<float>* obs,
                                std::vector<StaticRectSet>* rects) const {
  obs->resize(size_t(n) * kObsDim);
  rects->resize(n);
  for (int i = 0; i < n; ++i) {
    const uint32_t k = rng.Below(uint32_t(size_));
    std::memcpy(&(*obs)[size_t(i) * kObsDim], &obs_[size_t(k) * kObsDim], kObsDim * sizeof(float));
    (*rects)[i] = rects_[k];
  }
}

namespace {
template <class T>
void Put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
void PutVec(std::string& out, const std::vector<T>& v) {
  out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
struct Reader {
  const std::string& s;
  size_t pos = 0;
  void Raw(void* dst, size_t n) {
    if (pos + n > s.size()) throw std::runtime_error("replay state is truncated");
    std::memcpy(dst, s.data() + pos, n);
    pos += n;
  }
  template <class T>
  T Get() {
    T v;
    Raw(&v, sizeof(T));
    return v;
  }
  template <class T>
  void GetVec(std::vector<T>& v) {
    Raw(v.data(), v.size() * sizeof(T));
  }
};
// REP2: a layout's rectangles are its two boxes and kMaxObstacles obstacle slots. REP1 (before
// layouts had a variable number of obstacles) held the two boxes and exactly two obstacles; it
// still restores, its rectangles moved into the new slots and the rest absent.
constexpr uint32_t kReplayMagic = 0x32504552;    // "REP2"
constexpr uint32_t kReplayMagicV1 = 0x31504552;  // "REP1"
constexpr int kV1Rects = kNumBoxes + 2;
}  // namespace

std::string ReplayBuffer::Serialize() const {
  std::string out;
  Put(out, kReplayMagic);
  Put(out, int32_t(capacity_));
  Put(out, int32_t(size_));
  Put(out, int32_t(next_));
  Put(out, added_);
  PutVec(out, obs_);
  PutVec(out, next_obs_);
  PutVec(out, reward_);
  PutVec(out, terminal_);
  PutVec(out, action_);
  PutVec(out, rects_);
  return out;
}

uint64_t ReplayBuffer::SerializedBytes(int capacity) {
  constexpr uint64_t kHeader = 4 * sizeof(int32_t) + sizeof(uint64_t);
  constexpr uint64_t kPerSlot =
      2 * kObsDim * sizeof(float) + 2 * sizeof(float) + sizeof(int32_t) + sizeof(StaticRectSet);
  return kHeader + uint64_t(capacity) * kPerSlot;
}

void ReplayBuffer::Restore(const std::string& bytes) {
  Reader r{bytes};
  const uint32_t magic = r.Get<uint32_t>();
  if (magic != kReplayMagic && magic != kReplayMagicV1)
    throw std::runtime_error("replay state has a bad magic");
  const int cap = r.Get<int32_t>();
  if (cap != capacity_)
    throw std::runtime_error("replay state has capacity " + std::to_string(cap) + ", expected " +
                             std::to_string(capacity_));
  size_ = r.Get<int32_t>();
  next_ = r.Get<int32_t>();
  added_ = r.Get<uint64_t>();
  if (size_ < 0 || size_ > capacity_ || next_ < 0 || next_ >= capacity_)
    throw std::runtime_error("replay state has inconsistent counters");
  r.GetVec(obs_);
  r.GetVec(next_obs_);
  r.GetVec(reward_);
  r.GetVec(terminal_);
  r.GetVec(action_);
  if (magic == kReplayMagic) {
    r.GetVec(rects_);
  } else {
    for (StaticRectSet& set : rects_) {
      set = {};
      r.Raw(set.data(), kV1Rects * sizeof(Obb));
    }
  }
  if (r.pos != bytes.size()) throw std::runtime_error("replay state has trailing bytes");
}

std::string ReplayBuffer::Check(int num_actions) const {
  for (int slot = 0; slot < size_; ++slot)
    if (action_[size_t(slot)] < 0 || action_[size_t(slot)] >= num_actions)
      return "replay slot " + std::to_string(slot) + " has action " +
             std::to_string(action_[size_t(slot)]) + ", outside [0, " +
             std::to_string(num_actions) + ")";
  return "";
}

}  // namespace ddq
