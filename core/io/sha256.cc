#include "core/io/sha256.h"

#include <openssl/evp.h>

#include <stdexcept>

namespace ddq {

struct Sha256Hasher::Ctx {
  EVP_MD_CTX* md = nullptr;
  ~Ctx() { EVP_MD_CTX_free(md); }
};

namespace {
void Check(int ok, const char* what) {
  if (ok != 1) throw std::runtime_error(std::string("libcrypto SHA-256: ") + what + " failed");
}
}  // namespace

Sha256Hasher::Sha256Hasher() : ctx_(std::make_unique<Ctx>()) {
  ctx_->md = EVP_MD_CTX_new();
  if (!ctx_->md) throw std::runtime_error("libcrypto SHA-256: EVP_MD_CTX_new failed");
  Check(EVP_DigestInit_ex(ctx_->md, EVP_sha256(), nullptr), "init");
}

Sha256Hasher::~Sha256Hasher() = default;

void Sha256Hasher::Update(const void* data, size_t n) {
  if (n > 0) Check(EVP_DigestUpdate(ctx_->md, data, n), "update");
}

Sha256Digest Sha256Hasher::Final() {
  Sha256Digest d{};
  unsigned int len = 0;
  Check(EVP_DigestFinal_ex(ctx_->md, d.data(), &len), "final");
  if (len != d.size()) throw std::runtime_error("libcrypto SHA-256: digest of the wrong length");
  Check(EVP_DigestInit_ex(ctx_->md, EVP_sha256(), nullptr), "init");  // ready for the next one
  return d;
}

Sha256Digest Sha256(const void* data, size_t n) {
  Sha256Hasher h;
  h.Update(data, n);
  return h.Final();
}

std::string ToHex(const Sha256Digest& digest) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s(2 * digest.size(), '0');
  for (size_t i = 0; i < digest.size(); ++i) {
    s[2 * i] = kDigits[digest[i] >> 4];
    s[2 * i + 1] = kDigits[digest[i] & 0xf];
  }
  return s;
}

}  // namespace ddq
