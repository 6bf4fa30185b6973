#include "core/sim/layout_file.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "core/base/rng.h"
#include "core/config/config.h"

namespace ddq {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

double Number(const YAML::Node& n, const std::string& where) {
  try {
    const double v = n.as<double>();
    if (!std::isfinite(v)) ThrowConfigError(where, "must be a finite number");
    return v;
  } catch (const YAML::Exception&) {
    ThrowConfigError(where, "must be a number");
  }
}

Vec2 Pair(const YAML::Node& n, const std::string& where) {
  if (!n || !n.IsSequence() || n.size() != 2) ThrowConfigError(where, "must be a pair [x, y]");
  return {float(Number(n[0], where + "[0]")), float(Number(n[1], where + "[1]"))};
}

// A map key as text. A key that is itself a list or a map (`? [a, b]: 1`) has none: as<string>
// would throw YAML's own exception past every caller's ConfigError (found by tests/fuzz).
std::string Key(const YAML::Node& key, const std::string& where) {
  if (!key.IsScalar()) ThrowConfigError(where, "a key must be a plain name, not a list or a map");
  return key.Scalar();
}

void OnlyKeys(const YAML::Node& n, const std::vector<std::string>& keys, const std::string& where) {
  for (const auto& kv : n) {
    const std::string k = Key(kv.first, where);
    if (std::find(keys.begin(), keys.end(), k) == keys.end()) {
      std::string list;
      for (const auto& want : keys) list += (list.empty() ? "" : ", ") + want;
      ThrowConfigError(where + (where.back() == ' ' ? "" : ".") + k,
                       "unknown key (want " + list + ")");
    }
  }
}

Obb Body(const YAML::Node& n, const std::string& where) {
  if (!n.IsMap()) ThrowConfigError(where, "must be {size: [l, w], center: [x, y], angle_deg: a}");
  OnlyKeys(n, {"size", "center", "angle_deg"}, where);
  const Vec2 size = Pair(n["size"], where + ".size");
  if (!(size.x > 0 && size.y > 0)) ThrowConfigError(where + ".size", "both sides must be > 0");
  Obb b;
  b.half = {size.x / 2, size.y / 2};
  b.center = Pair(n["center"], where + ".center");
  b.angle = n["angle_deg"] ? float(Number(n["angle_deg"], where + ".angle_deg") * kDegree) : 0.f;
  return b;
}

template <size_t N>
std::array<Vec2, N> Points(const YAML::Node& n, const std::string& where) {
  if (!n.IsSequence() || n.size() != N)
    ThrowConfigError(where, "must be a list of " + std::to_string(N) + " [x, y] points");
  std::array<Vec2, N> out;
  for (size_t k = 0; k < N; ++k) out[k] = Pair(n[k], where + "[" + std::to_string(k) + "]");
  return out;
}

// `at` prefixes every field's name: "file.yaml: " for a file of one layout, "file.yaml: lab."
// for the layout named lab.
Layout OneLayout(const ArenaDef& def, const YAML::Node& n, const std::string& at) {
  // The layout itself: "file.yaml" or "file.yaml: lab".
  const std::string where = at.substr(0, at.size() - (at.back() == ' ' ? 2 : 1));
  if (!n.IsMap()) ThrowConfigError(where, "a layout must be a map with boxes and obstacles");
  OnlyKeys(n, {"boxes", "obstacles", "starts", "targets"}, at);
  const YAML::Node boxes = n["boxes"], obstacles = n["obstacles"];
  if (!boxes || !boxes.IsSequence() || boxes.size() != kNumBoxes)
    ThrowConfigError(at + "boxes", "must list exactly " + std::to_string(kNumBoxes) +
                                       " boxes: where the robots start, then where they re-form");
  // Obstacles are optional (an empty field), up to the room a layout has for them.
  if (obstacles && !obstacles.IsSequence())
    ThrowConfigError(at + "obstacles", "must be a list of obstacles");
  if (obstacles && obstacles.size() > size_t(kMaxObstacles))
    ThrowConfigError(at + "obstacles", "lists " + std::to_string(obstacles.size()) +
                                           " obstacles; a layout " + "holds at most " +
                                           std::to_string(kMaxObstacles));
  Layout l;
  l.family = ObstacleFamily::kFile;
  for (size_t b = 0; b < kNumBoxes; ++b) {
    l.boxes[b] = Body(boxes[b], at + "boxes[" + std::to_string(b) + "]");
    l.box_size[b] = -1;  // not one of the paper's three sizes
  }
  for (size_t o = 0; obstacles && o < obstacles.size(); ++o)
    l.obstacles[o] = Body(obstacles[o], at + "obstacles[" + std::to_string(o) + "]");
  const auto grasp_start = GraspPoints(def, l.boxes[0]),
             grasp_target = GraspPoints(def, l.boxes[1]);
  for (int i = 0; i < kNumRobots; ++i) l.starts[size_t(i)] = grasp_start[size_t(i)];
  for (int j = 0; j < kNumTargets; ++j) l.targets[size_t(j)] = grasp_target[size_t(j)];
  if (n["starts"]) l.starts = Points<kNumRobots>(n["starts"], at + "starts");
  if (n["targets"]) l.targets = Points<kNumTargets>(n["targets"], at + "targets");
  if (const std::string why = CheckLayout(def, l); !why.empty())
    ThrowConfigError(where, "invalid layout: " + why);
  return l;
}

}  // namespace

std::vector<NamedLayout> ParseLayouts(const ArenaDef& def, const std::string& yaml,
                                      const std::string& origin, const std::string& single_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    ThrowConfigError(origin, std::string("not valid YAML: ") + e.what());
  }
  if (!root.IsMap() || root.size() == 0)
    ThrowConfigError(origin, "must hold a layout or a map of named layouts");
  std::vector<NamedLayout> out;
  if (root["boxes"]) {
    out.push_back({single_name, OneLayout(def, root, origin + ": ")});
    return out;
  }
  for (const auto& kv : root) {
    const std::string name = Key(kv.first, origin);
    out.push_back({name, OneLayout(def, kv.second, origin + ": " + name + ".")});
  }
  return out;
}

Layout JitterStarts(const ArenaDef& def, const Layout& layout, uint64_t seed) {
  Rng rng(MixSeed(seed, 0x4A4954544552ull /* "JITTER" */));
  for (int attempt = 0; attempt < 100; ++attempt) {
    Layout l = layout;
    for (int i = 0; i < kNumRobots; ++i) {
      const float rad = float(def.start_noise * std::sqrt(rng.Uniform()));
      const float ang = float(rng.Uniform(0, 2 * std::numbers::pi));
      l.starts[size_t(i)] = layout.starts[size_t(i)] + rad * Rotate({1, 0}, ang);
    }
    if (CheckLayout(def, l).empty()) return l;
  }
  return layout;
}

const NamedLayout& FindLayout(const std::vector<NamedLayout>& layouts, const std::string& name,
                              const std::string& origin) {
  if (layouts.empty()) ThrowConfigError(origin, "holds no layout");
  if (name.empty()) return layouts.front();
  std::string names;
  for (const NamedLayout& l : layouts) {
    if (l.name == name) return l;
    names += (names.empty() ? "" : ", ") + l.name;
  }
  throw ConfigError("--layout-name '" + name + "': " + origin + " has " + names);
}

std::vector<NamedLayout> LoadLayouts(const ArenaDef& def, const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowConfigError(path, "cannot open the layout file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseLayouts(def, ss.str(), path, std::filesystem::path(path).stem().string());
}

}  // namespace ddq
