// SHA-256 (FIPS 180-4), for the checksums of snapshot and checkpoint files. Written from the
// standard's text; no external crypto library.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace ddq {

using Sha256Digest = std::array<uint8_t, 32>;

// Incremental hashing: any number of Update calls, then Final. Final returns the digest of
// everything passed since construction (or since the previous Final) and resets the hasher,
// so one object can hash several messages in turn.
class Sha256Hasher {
 public:
  Sha256Hasher();

  void Update(const void* data, size_t n);
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  Sha256Digest Final();

 private:
  void Reset();
  void Compress(const uint8_t* block);  // one 64-byte block into state_

  std::array<uint32_t, 8> state_;
  std::array<uint8_t, 64> buffer_;  // a partial block awaiting more input
  size_t buffered_ = 0;             // bytes used in buffer_
  uint64_t total_bytes_ = 0;        // message length so far (the padding needs it in bits)
};

// One-shot digest of n bytes at data.
Sha256Digest Sha256(const void* data, size_t n);
inline Sha256Digest Sha256(std::string_view s) { return Sha256(s.data(), s.size()); }

// Lower-case hex, 64 characters.
std::string ToHex(const Sha256Digest& digest);

}  // namespace ddq
