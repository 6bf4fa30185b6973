// Config: YAML files and --set overrides mapped one-to-one onto definition structs.
//
// Every definition struct (ArenaDef, OracleDef, ...) describes its fields once, through a
// FieldVisitor: name, reference, allowed range and a doc string with units. The same
// description drives YAML loading, `--set a.b=value`, range checks, the resolved-config dump
// and `ddq config --doc`. An unknown key or a bad value throws ConfigError naming the key;
// nothing falls back silently to a default.
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

namespace ddq {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws ConfigError("where: why"): `where` names the file, key or entry that is wrong.
[[noreturn]] inline void ThrowConfigError(const std::string& where, const std::string& why) {
  throw ConfigError(where + ": " + why);
}

// Visits the fields of one definition struct. Ranges are inclusive.
class FieldVisitor {
 public:
  virtual ~FieldVisitor() = default;
  virtual void Field(const char* name, double& value, double lo, double hi, const char* doc) = 0;
  virtual void Field(const char* name, int& value, int lo, int hi, const char* doc) = 0;
  virtual void Field(const char* name, uint64_t& value, const char* doc) = 0;
  virtual void Field(const char* name, bool& value, const char* doc) = 0;
  // A string restricted to `choices` (empty = any string).
  virtual void Field(const char* name, std::string& value, const std::vector<std::string>& choices,
                     const char* doc) = 0;

  // An enum field, read and written by the names in `choices` (so YAML and --set keep their
  // words, and the step loops compare enums, never strings).
  template <class E>
  void Enum(const char* name, E& value, std::initializer_list<std::pair<const char*, E>> choices,
            const char* doc) {
    std::vector<std::string> names;
    std::string text;
    for (const auto& [n, e] : choices) {
      names.emplace_back(n);
      if (e == value) text = n;
    }
    Field(name, text, names, doc);
    for (const auto& [n, e] : choices)
      if (text == n) value = e;
  }
};

// A named section ("arena", "learner", ...) and the function that visits its fields.
struct ConfigSection {
  std::string name;
  std::function<void(FieldVisitor&)> visit;
  // Cross-field checks after loading; throws ConfigError naming the key(s).
  std::function<void()> validate;
};

// A schema is the list of sections of one root config object; it refers to that object.
class ConfigSchema {
 public:
  void Add(ConfigSection section) { sections_.push_back(std::move(section)); }

  // Applies a YAML document (a map of section -> map of field -> value).
  void ApplyYamlText(const std::string& text, const std::string& origin);
  void ApplyYamlFile(const std::string& path);
  // Applies one "section.field=value" override.
  void ApplySet(const std::string& assignment);
  // Runs every section's cross-field validation.
  void Validate() const;
  // The fully resolved config as YAML, with each field's doc as a comment.
  std::string ToYaml(bool with_docs) const;
  // Every key with its type, range, default and doc, one per line.
  std::string Describe() const;

 private:
  ConfigSection* FindSection(const std::string& name);
  std::vector<ConfigSection> sections_;
};

}  // namespace ddq
