#include "core/io/sha256.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace ddq {
namespace {

// Vectors from NIST's SHA-256 examples (FIPS 180-4 companion document) and the classic
// one-million-'a' test.
TEST(Sha256, EmptyString) {
  EXPECT_EQ(ToHex(Sha256("", 0)),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Sha256, Abc) {
  EXPECT_EQ(ToHex(Sha256("abc", 3)),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, TwoBlockMessage448Bits) {
  const std::string m = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
  ASSERT_EQ(m.size() * 8, 448u);
  EXPECT_EQ(ToHex(Sha256(m)), "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, Message896Bits) {
  const std::string m =
      "abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlm"
      "nopqrsmnopqrstnopqrstu";
  ASSERT_EQ(m.size() * 8, 896u);
  EXPECT_EQ(ToHex(Sha256(m)), "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
}

TEST(Sha256, OneMillionAInUnevenChunks) {
  const std::string chunk(997, 'a');  // 997 is prime: chunk edges wander across block edges
  Sha256Hasher h;
  size_t left = 1000000;
  size_t step = 1;
  while (left > 0) {
    const size_t n = std::min({left, step, chunk.size()});
    h.Update(chunk.data(), n);
    left -= n;
    step = step * 3 + 1;  // 1, 4, 13, 40, ... then capped at 997
  }
  EXPECT_EQ(ToHex(h.Final()), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// Every message length around the padding boundaries (55, 56, 63, 64 bytes ...), split at every
// point, must hash the same incrementally as in one go.
TEST(Sha256, IncrementalMatchesOneShotAtEveryLengthAndSplit) {
  std::string m;
  for (int i = 0; i < 140; ++i) m.push_back(char('a' + i % 26));
  for (size_t len = 0; len <= m.size(); ++len) {
    const Sha256Digest want = Sha256(m.data(), len);
    for (size_t split = 0; split <= len; ++split) {
      Sha256Hasher h;
      h.Update(m.data(), split);
      h.Update(m.data() + split, len - split);
      ASSERT_EQ(h.Final(), want) << "len " << len << " split " << split;
    }
  }
}

TEST(Sha256, FinalResetsTheHasher) {
  Sha256Hasher h;
  h.Update("abc");
  h.Final();
  h.Update("abc");
  EXPECT_EQ(ToHex(h.Final()), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(ToHex(h.Final()), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

}  // namespace
}  // namespace ddq
