#include "core/io/snapshot_io.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <utility>

#include "core/io/files.h"
#include "core/io/sha256.h"

namespace ddq {
namespace {

namespace fs = std::filesystem;

// protobuf refuses messages of 2 GiB or more.
constexpr size_t kMaxEnvelopeBytes = INT_MAX;

// A short, printable rendering of untrusted text for an error message.
std::string Quote(std::string_view s) {
  constexpr size_t kMax = 40;
  std::string out = "'";
  for (size_t i = 0; i < s.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(char(c));
    } else {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\x%02x", c);
      out += hex;
    }
  }
  if (s.size() > kMax) out += "...";
  return out + "'";
}

// --- Protobuf wire format, by hand: the writer streams the payload without copying it into a
// message, and a reader that protobuf refuses is told where the bytes stop making sense. ---

void AppendVarint(std::string* out, uint64_t v) {
  while (v >= 0x80) {
    out->push_back(char(uint8_t(v) | 0x80));
    v >>= 7;
  }
  out->push_back(char(v));
}

// Tag and length of a length-delimited field (wire type 2).
std::string LenFieldHeader(int field, size_t length) {
  std::string h;
  AppendVarint(&h, uint64_t(field) << 3 | 2);
  AppendVarint(&h, length);
  return h;
}

// The first bytes of every envelope we write: field 1 (magic), length 12, "ddq-snapshot".
const std::string& MagicPrefix() {
  static const std::string prefix = LenFieldHeader(1, sizeof(kSnapshotMagic) - 1) + kSnapshotMagic;
  return prefix;
}

enum class WireStatus { kOk, kTruncated, kCorrupt };

struct WireScan {
  WireStatus status = WireStatus::kOk;
  std::string detail;
};

std::string EnvelopeFieldName(uint64_t field) {
  const auto* f = pb::SnapshotFile::descriptor()->FindFieldByNumber(int(field));
  return "field " + std::to_string(field) + (f ? " (" + f->name() + ")" : std::string());
}

// Reads a varint at *pos; kTruncated if the bytes end inside it, kCorrupt if it is too long.
WireStatus ReadVarint(std::string_view b, size_t* pos, uint64_t* v) {
  *v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (*pos >= b.size()) return WireStatus::kTruncated;
    const uint8_t byte = uint8_t(b[(*pos)++]);
    *v |= uint64_t(byte & 0x7f) << shift;
    if (!(byte & 0x80)) return WireStatus::kOk;
  }
  return WireStatus::kCorrupt;
}

// Walks the top-level fields of a message to say why protobuf refused it.
WireScan ScanWire(std::string_view b) {
  size_t pos = 0;
  while (pos < b.size()) {
    const size_t start = pos;
    uint64_t tag = 0;
    if (const WireStatus s = ReadVarint(b, &pos, &tag); s != WireStatus::kOk)
      return {s, "bad field tag at byte " + std::to_string(start)};
    const uint64_t field = tag >> 3;
    const int wire_type = int(tag & 7);
    if (field == 0)
      return {WireStatus::kCorrupt, "field number 0 at byte " + std::to_string(start)};
    uint64_t need = 0;
    switch (wire_type) {
      case 0: {
        uint64_t ignored;
        if (const WireStatus s = ReadVarint(b, &pos, &ignored); s != WireStatus::kOk)
          return {s, "the file ends inside " + EnvelopeFieldName(field) + " at byte " +
                         std::to_string(start)};
        continue;
      }
      case 1:
        need = 8;
        break;
      case 5:
        need = 4;
        break;
      case 2:
        if (const WireStatus s = ReadVarint(b, &pos, &need); s != WireStatus::kOk)
          return {
              s, "bad length of " + EnvelopeFieldName(field) + " at byte " + std::to_string(start)};
        break;
      default:
        return {WireStatus::kCorrupt, "unexpected wire type " + std::to_string(wire_type) + " of " +
                                          EnvelopeFieldName(field) + " at byte " +
                                          std::to_string(start)};
    }
    const size_t remain = b.size() - pos;
    if (need > remain) {
      return {WireStatus::kTruncated, "the file ends inside " + EnvelopeFieldName(field) +
                                          ", which needs " + std::to_string(need) +
                                          " bytes from byte " + std::to_string(pos) + " but " +
                                          std::to_string(remain) + " remain"};
    }
    pos += need;
  }
  return {};
}

std::string ShapeText(const google::protobuf::RepeatedField<int64_t>& shape) {
  std::string s = "[";
  for (int i = 0; i < shape.size(); ++i) s += (i ? "," : "") + std::to_string(shape[i]);
  return s + "]";
}

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? "," : "") + std::to_string(shape[i]);
  return s + "]";
}

// "ckpt-000000012.ddq" -> 12; nullopt for any other name, including non-canonical spellings of
// an index ("ckpt-12.ddq"), so each index has exactly one file name.
std::optional<uint64_t> CheckpointIndex(const std::string& name) {
  constexpr std::string_view kPrefix = "ckpt-", kSuffix = ".ddq";
  if (name.size() <= kPrefix.size() + kSuffix.size() || !name.starts_with(kPrefix) ||
      !name.ends_with(kSuffix)) {
    return std::nullopt;
  }
  const std::string_view digits(name.data() + kPrefix.size(),
                                name.size() - kPrefix.size() - kSuffix.size());
  if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  uint64_t index = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
  if (ec != std::errc() || end != digits.data() + digits.size()) return std::nullopt;
  if (fs::path(CheckpointPath("", index)).filename().string() != name) return std::nullopt;
  return index;
}

}  // namespace

// --- The envelope ---

std::string BuildEnvelope(const std::string& kind, const std::string& payload) {
  if (kind.empty()) throw std::invalid_argument("BuildEnvelope: empty kind");
  if (payload.size() > kMaxEnvelopeBytes - 256) {
    throw SnapshotError(kind + " envelope", "payload of " + std::to_string(payload.size()) +
                                                " bytes exceeds protobuf's 2 GiB limit");
  }
  pb::SnapshotFile f;
  f.set_magic(kSnapshotMagic);
  f.set_kind(kind);
  f.set_payload(payload);
  const Sha256Digest digest = Sha256(payload);
  f.set_sha256(digest.data(), digest.size());
  std::string out;
  if (!f.SerializeToString(&out)) throw SnapshotError(kind + " envelope", "serialization failed");
  return out;
}

std::string ParseEnvelope(const std::string& bytes, const std::string& expected_kind,
                          const std::string& origin) {
  if (bytes.empty()) throw SnapshotError(origin, "truncated: empty (0 bytes)");
  if (bytes.size() > kMaxEnvelopeBytes) {
    throw SnapshotError(
        origin, "too large for a ddq snapshot (" + std::to_string(bytes.size()) + " bytes)");
  }
  const std::string& prefix = MagicPrefix();
  const size_t n = std::min(bytes.size(), prefix.size());
  const bool starts_with_magic = bytes.compare(0, n, prefix, 0, n) == 0;
  const std::string size_text = " (" + std::to_string(bytes.size()) + " bytes in all)";

  pb::SnapshotFile f;
  if (!f.ParseFromString(bytes)) {
    if (!starts_with_magic)
      throw SnapshotError(origin,
                          "not a ddq snapshot: it does not start with the magic" + size_text);
    const WireScan scan = ScanWire(bytes);
    if (scan.status == WireStatus::kTruncated)
      throw SnapshotError(origin, "truncated: " + scan.detail + size_text);
    throw SnapshotError(
        origin, "corrupt: " + (scan.detail.empty() ? "the envelope does not parse" : scan.detail) +
                    size_text);
  }
  if (f.magic() != kSnapshotMagic) {
    throw SnapshotError(
        origin, "not a ddq snapshot: " +
                    (f.magic().empty() ? std::string("no magic") : "magic " + Quote(f.magic())) +
                    ", expected '" + kSnapshotMagic + "'" + size_text);
  }
  if (f.sha256().empty())
    throw SnapshotError(origin, "truncated: no checksum after the payload" + size_text);
  if (f.sha256().size() != 32) {
    throw SnapshotError(origin, "corrupt: the checksum has " + std::to_string(f.sha256().size()) +
                                    " bytes, expected 32");
  }
  const Sha256Digest digest = Sha256(f.payload());
  if (f.sha256().compare(0, 32, reinterpret_cast<const char*>(digest.data()), 32) != 0) {
    Sha256Digest recorded;
    std::copy(f.sha256().begin(), f.sha256().end(), recorded.begin());
    throw SnapshotError(origin, "checksum mismatch: the " + std::to_string(f.payload().size()) +
                                    "-byte payload hashes to " + ToHex(digest) +
                                    ", the file records " + ToHex(recorded));
  }
  if (f.kind().empty()) {
    throw SnapshotError(origin, "truncated: no kind after the checksum (expected '" +
                                    expected_kind + "')" + size_text);
  }
  if (f.kind() != expected_kind) {
    throw SnapshotError(origin,
                        "wrong kind " + Quote(f.kind()) + ", expected '" + expected_kind + "'");
  }
  return std::move(*f.mutable_payload());
}

Sha256Digest WriteEnvelope(const std::string& path, const std::string& kind,
                           const std::string& payload) {
  if (kind.empty()) throw std::invalid_argument("WriteEnvelope: empty kind for '" + path + "'");
  if (payload.size() > kMaxEnvelopeBytes - 256) {
    throw SnapshotError(path, "payload of " + std::to_string(payload.size()) +
                                  " bytes exceeds protobuf's 2 GiB limit");
  }
  // The same bytes as BuildEnvelope (fields in number order, as protobuf writes them), streamed
  // so a large checkpoint payload is not copied.
  const Sha256Digest digest = Sha256(payload);
  // proto3 leaves an empty field out.
  const std::string head =
      MagicPrefix() + (payload.empty() ? std::string() : LenFieldHeader(2, payload.size()));
  const std::string tail =
      LenFieldHeader(3, digest.size()) +
      std::string(reinterpret_cast<const char*>(digest.data()), digest.size()) +
      LenFieldHeader(4, kind.size()) + kind;
  // The whole file's digest: what `sha256sum` will print.
  return WriteFileAtomic(path, {head, payload, tail});
}

std::string ReadEnvelope(const std::string& path, const std::string& expected_kind) {
  return ParseEnvelope(ReadFileBounded(path, kMaxEnvelopeBytes), expected_kind, path);
}

// --- Snapshots ---

void WriteSnapshot(const std::string& path, const pb::Snapshot& snapshot) {
  std::string payload;
  if (!snapshot.SerializeToString(&payload))
    throw SnapshotError(path, "cannot serialize the snapshot (over 2 GiB?)");
  const Sha256Digest file_digest = WriteEnvelope(path, kSnapshotKind, payload);
  // "<hex>  <name>": `sha256sum -c <path>.sha256` checks the file, e.g. after a download.
  const std::string line = ToHex(file_digest) + "  " + fs::path(path).filename().string() + "\n";
  WriteFileAtomic(path + ".sha256", {line});
}

namespace {

pb::Snapshot ParseSnapshotPayload(const std::string& payload, const std::string& origin) {
  pb::Snapshot snapshot;
  if (!snapshot.ParseFromString(payload))
    throw SnapshotError(origin, "corrupt: the checksum matches but the payload is not a Snapshot");
  return snapshot;
}

}  // namespace

pb::Snapshot ParseSnapshot(const std::string& envelope_bytes, const std::string& origin) {
  return ParseSnapshotPayload(ParseEnvelope(envelope_bytes, kSnapshotKind, origin), origin);
}

pb::Snapshot ReadSnapshot(const std::string& path) {
  return ParseSnapshotPayload(ReadEnvelope(path, kSnapshotKind), path);
}

void CheckTensors(const google::protobuf::RepeatedPtrField<pb::Tensor>& got,
                  const std::vector<LayerShape>& want, const std::string& origin) {
  std::unordered_map<std::string, int> got_index;
  for (int i = 0; i < got.size(); ++i) {
    if (!got_index.emplace(got[i].name(), i).second)
      throw SnapshotError(origin, "layer " + Quote(got[i].name()) + " appears twice");
  }
  std::unordered_map<std::string, size_t> want_index;
  for (size_t i = 0; i < want.size(); ++i) {
    if (!want_index.emplace(want[i].name, i).second)
      throw std::invalid_argument("CheckTensors: layer '" + want[i].name + "' wanted twice");
  }

  // Names first, so a renamed layer reads as such rather than as a shape error.
  for (const LayerShape& w : want) {
    if (got_index.count(w.name)) continue;
    std::string unexpected;
    for (const pb::Tensor& t : got) {
      if (!want_index.count(t.name())) {
        unexpected = Quote(t.name());
        break;
      }
    }
    throw SnapshotError(
        origin,
        "missing layer '" + w.name + "'" +
            (unexpected.empty() ? "" : " (found unexpected layer " + unexpected + " instead)"));
  }
  for (const pb::Tensor& t : got) {
    if (!want_index.count(t.name()))
      throw SnapshotError(origin, "unexpected layer " + Quote(t.name()));
  }
  // Now both hold the same names, each once: only the order can differ.
  for (size_t i = 0; i < want.size(); ++i) {
    if (got[int(i)].name() != want[i].name) {
      throw SnapshotError(origin, "layer " + std::to_string(i) + " is " +
                                      Quote(got[int(i)].name()) + ", expected '" + want[i].name +
                                      "' (layers out of order)");
    }
  }
  for (size_t i = 0; i < want.size(); ++i) {
    const pb::Tensor& t = got[int(i)];
    const LayerShape& w = want[i];
    const bool same_shape = size_t(t.shape_size()) == w.shape.size() &&
                            std::equal(w.shape.begin(), w.shape.end(), t.shape().begin());
    if (!same_shape) {
      throw SnapshotError(origin, "layer '" + w.name + "' has shape " + ShapeText(t.shape()) +
                                      ", expected " + ShapeText(w.shape));
    }
    uint64_t count = 1;
    for (const int64_t d : w.shape) {
      if (d < 0) {
        throw SnapshotError(origin,
                            "layer '" + w.name + "': negative dimension in " + ShapeText(w.shape));
      }
      count *= uint64_t(d);  // dims already match a real tensor's, so no overflow in practice
    }
    if (uint64_t(t.data_size()) != count) {
      throw SnapshotError(origin, "layer '" + w.name + "' has " + std::to_string(t.data_size()) +
                                      " values, its shape " + ShapeText(w.shape) + " needs " +
                                      std::to_string(count));
    }
    int bad = 0, first_bad = -1;
    for (int k = 0; k < t.data_size(); ++k) {
      if (!std::isfinite(t.data(k))) {
        if (bad++ == 0) first_bad = k;
      }
    }
    if (bad > 0) {
      const float v = t.data(first_bad);
      throw SnapshotError(origin, "layer '" + w.name + "' has " + std::to_string(bad) +
                                      " non-finite value" + (bad > 1 ? "s" : "") + " (first: " +
                                      (std::isnan(v) ? "NaN"
                                       : v > 0       ? "+Inf"
                                                     : "-Inf") +
                                      " at index " + std::to_string(first_bad) + ")");
    }
  }
}

// --- Rotating checkpoints ---

std::string CheckpointPath(const std::string& dir, uint64_t index) {
  char name[40];
  std::snprintf(name, sizeof(name), "ckpt-%09llu.ddq", static_cast<unsigned long long>(index));
  return (fs::path(dir) / name).string();
}

std::vector<std::string> ListCheckpoints(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec == std::errc::no_such_file_or_directory) return {};
  if (ec) throw SnapshotError(dir, "cannot list checkpoints: " + ec.message());
  std::vector<uint64_t> indices;
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const std::optional<uint64_t> index = CheckpointIndex(it->path().filename().string());
    std::error_code type_ec;
    if (index && it->is_regular_file(type_ec)) indices.push_back(*index);
  }
  if (ec) throw SnapshotError(dir, "cannot list checkpoints: " + ec.message());
  std::sort(indices.rbegin(), indices.rend());
  std::vector<std::string> paths;
  paths.reserve(indices.size());
  for (const uint64_t i : indices) paths.push_back(CheckpointPath(dir, i));
  return paths;
}

std::optional<LoadedCheckpoint> LoadLatestGoodCheckpoint(const std::string& dir,
                                                         const std::string& kind,
                                                         std::vector<std::string>* all_skipped,
                                                         const PayloadCheck& check) {
  LoadedCheckpoint loaded;
  for (const std::string& path : ListCheckpoints(dir)) {
    try {
      loaded.payload = ReadEnvelope(path, kind);
    } catch (const SnapshotError& e) {
      loaded.skipped.push_back(e.what());
      continue;
    }
    const std::string why = check ? check(loaded.payload) : "";
    if (why.empty()) {
      loaded.path = path;
      return loaded;
    }
    loaded.skipped.push_back(path + ": " + why);
  }
  if (all_skipped) *all_skipped = std::move(loaded.skipped);
  return std::nullopt;
}

void PruneCheckpoints(const std::string& dir, int keep) {
  if (keep < 0) throw std::invalid_argument("PruneCheckpoints: keep must be >= 0");
  const std::vector<std::string> paths = ListCheckpoints(dir);
  for (size_t i = size_t(keep); i < paths.size(); ++i) {
    std::error_code ec;
    fs::remove(paths[i], ec);
    if (ec && ec != std::errc::no_such_file_or_directory)
      throw SnapshotError(paths[i], "cannot delete old checkpoint: " + ec.message());
  }
}

}  // namespace ddq
