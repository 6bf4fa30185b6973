// A generalisation suite (docs/LEARNING.md, "The generalisation suite"): named layout families,
// each a world of its own (arena overrides of the layout distribution) or the layouts of a
// layout file, each drawn from its own seed domain on the validation or test split, so that a
// policy is measured family by family on worlds it may never have trained on, with the oracle
// beside it to show what is solvable.
//
//   episodes: 100                # per family (ddq eval --episodes overrides it)
//   families:
//     gate: {}                   # the paper's world
//     wall_door:
//       arena: {family_gate: 0, family_wall: 1, door_width_min: 0.7, door_width_max: 1.0}
//     paper_layouts:
//       layouts: layouts/paper.yaml   # relative to the suite file
//
// Each family starts from the policy's arena with the world distribution (the layout keys and
// the dynamics randomisation) put back to the paper's defaults, then applies its own `arena`
// keys, so a family means the same world whatever the policy trained on.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/config/arena_def.h"
#include "core/config/oracle_def.h"
#include "core/sim/evaluate.h"
#include "core/sim/layout_file.h"

namespace ddq {

struct SuiteFamily {
  std::string name;
  ArenaDef arena;                    // the family's world
  std::string layout_file;           // set for a family of file layouts
  std::vector<NamedLayout> layouts;  // that file's layouts; empty for a generated family
};

struct Suite {
  int episodes = 100;
  std::vector<SuiteFamily> families;
};

// `def` with every key of the world distribution (boxes, obstacle families and their ranges,
// box distances, the gate, start noise, clearance) and of the dynamics randomisation set back to
// the defaults, i.e. the paper's world with perfect robots. Everything else (dynamics, sensing,
// reward) is kept: it is part of what the policy was trained for.
ArenaDef PapersWorld(const ArenaDef& def);
// `def` with the dynamics randomisation off (the robots do what they are told), all else kept.
ArenaDef PerfectRobots(const ArenaDef& def);

// Reads a suite file against the policy's arena `base`. Throws ConfigError naming the file, the
// family and the key on any problem (unknown key, bad value, an unreadable layout file, a world
// that cannot generate a layout).
Suite LoadSuite(const ArenaDef& base, const std::string& path);
Suite ParseSuite(const ArenaDef& base, const std::string& yaml, const std::string& origin,
                 const std::string& dir);

// The k-th episode seed of a family on a split: its own domain (the family's name mixed into
// the split's seed), so families never share draws and validation never meets test.
uint64_t SuiteSeed(const std::string& family, EvalSplit split, int k);

// The family named `name`; throws ConfigError naming the suite file and the families it has.
const SuiteFamily& FindFamily(const Suite& suite, const std::string& name,
                              const std::string& origin);

// Episode k of a family on a split: GenerateLayout(family.arena, seed) for a generated family,
// else the file's layouts in turn, each with its starts jittered from the seed.
EpisodeStats PlaySuiteEpisode(Arena& arena, Controller& controller, const SuiteFamily& family,
                              EvalSplit split, int k);

// `episodes` episodes of one family on a split, with `controller`. A generated family plays
// GenerateLayout(family.arena, seed); a file family cycles through its layouts, each with its
// starts jittered from the seed.
std::vector<EpisodeStats> SuiteEpisodes(const SuiteFamily& family, Controller& controller,
                                        int episodes, EvalSplit split);

// Every family's episodes on a split, `episodes` shared evenly (at least one each), pooled.
EvalMetrics EvaluateOnSuite(const Suite& suite, Controller& controller, int episodes,
                            EvalSplit split);

// A policy against the oracle, family by family (`ddq eval --suite`).
struct SuiteFamilyReport {
  std::string name;
  EvalMetrics policy;
  std::optional<EvalMetrics> oracle;  // when asked for
};
struct SuiteReport {
  int episodes_per_family = 0;
  std::vector<SuiteFamilyReport> families;  // in the suite's order
  // Every family's episodes pooled: each family has the same number, so the pool weighs them
  // alike.
  EvalMetrics policy;
  std::optional<EvalMetrics> oracle;
  std::string worst_family;  // the policy's lowest achievement rate (the first, on a tie)
  double worst_achievement_rate = 0;
};

// `episodes` episodes of every family on a split (0: the suite's own count) with `policy`, and,
// when `oracle` is given, the oracle planned with it on the same episodes.
SuiteReport CompareOnSuite(const Suite& suite, Controller& policy, const OracleDef* oracle,
                           int episodes, EvalSplit split);

}  // namespace ddq
