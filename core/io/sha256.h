// SHA-256, for the checksums of snapshot and checkpoint files and of weights samples: a thin
// wrapper over OpenSSL's libcrypto (EVP), which Fast DDS already pulls in.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace ddq {

using Sha256Digest = std::array<uint8_t, 32>;

// Incremental hashing: any number of Update calls, then Final. Final returns the digest of
// everything passed since construction (or since the previous Final) and resets the hasher,
// so one object can hash several messages in turn. Throws std::runtime_error if libcrypto
// fails (out of memory).
class Sha256Hasher {
 public:
  Sha256Hasher();
  ~Sha256Hasher();
  Sha256Hasher(const Sha256Hasher&) = delete;
  Sha256Hasher& operator=(const Sha256Hasher&) = delete;

  void Update(const void* data, size_t n);
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  Sha256Digest Final();

 private:
  struct Ctx;
  std::unique_ptr<Ctx> ctx_;
};

// One-shot digest of n bytes at data.
Sha256Digest Sha256(const void* data, size_t n);
inline Sha256Digest Sha256(std::string_view s) { return Sha256(s.data(), s.size()); }

// Lower-case hex, 64 characters.
std::string ToHex(const Sha256Digest& digest);

}  // namespace ddq
