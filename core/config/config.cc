#include "core/config/config.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

namespace ddq {
namespace {

std::string FormatDouble(double v) {
  std::ostringstream os;
  os << std::setprecision(std::numeric_limits<double>::max_digits10) << v;
  // Prefer the shortest representation that round-trips.
  for (int p = 1; p <= 17; ++p) {
    std::ostringstream s;
    s << std::setprecision(p) << v;
    if (std::strtod(s.str().c_str(), nullptr) == v) return s.str();
  }
  return os.str();
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// Parses `text` into the field called `name` of the visited section, with range checks.
class SetVisitor : public FieldVisitor {
 public:
  SetVisitor(std::string key, std::string field, std::string text)
      : key_(std::move(key)), field_(std::move(field)), text_(std::move(text)) {}
  bool found() const { return found_; }

  void Field(const char* name, double& value, double lo, double hi, const char*) override {
    if (!Match(name)) return;
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(text_.c_str(), &end);
    if (text_.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
      Fail("is not a finite number");
    if (v < lo || v > hi) FailRange(FormatDouble(lo), FormatDouble(hi));
    value = v;
  }
  void Field(const char* name, int& value, int lo, int hi, const char*) override {
    if (!Match(name)) return;
    errno = 0;
    char* end = nullptr;
    const long v = std::strtol(text_.c_str(), &end, 10);
    if (text_.empty() || *end != '\0' || errno == ERANGE) Fail("is not an integer");
    if (v < lo || v > hi) FailRange(std::to_string(lo), std::to_string(hi));
    value = static_cast<int>(v);
  }
  void Field(const char* name, uint64_t& value, const char*) override {
    if (!Match(name)) return;
    errno = 0;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(text_.c_str(), &end, 10);
    if (text_.empty() || text_[0] == '-' || *end != '\0' || errno == ERANGE)
      Fail("is not a non-negative 64-bit integer");
    value = v;
  }
  void Field(const char* name, bool& value, const char*) override {
    if (!Match(name)) return;
    if (text_ == "true" || text_ == "yes" || text_ == "on" || text_ == "1") {
      value = true;
    } else if (text_ == "false" || text_ == "no" || text_ == "off" || text_ == "0") {
      value = false;
    } else {
      Fail("is not a boolean (true/false)");
    }
  }
  void Field(const char* name, std::string& value, const std::vector<std::string>& choices,
             const char*) override {
    if (!Match(name)) return;
    if (!choices.empty()) {
      bool ok = false;
      for (const auto& c : choices) ok = ok || c == text_;
      if (!ok) Fail("is not one of: " + Join(choices));
    }
    value = text_;
  }

 private:
  bool Match(const char* name) {
    if (field_ != name) return false;
    found_ = true;
    return true;
  }
  [[noreturn]] void Fail(const std::string& why) {
    throw ConfigError("config key '" + key_ + "': value '" + text_ + "' " + why);
  }
  [[noreturn]] void FailRange(const std::string& lo, const std::string& hi) {
    Fail("is out of range [" + lo + ", " + hi + "]");
  }
  std::string key_, field_, text_;
  bool found_ = false;
};

// Writes "name: value  # doc" lines.
class EmitVisitor : public FieldVisitor {
 public:
  EmitVisitor(std::ostringstream& os, bool docs, bool describe, std::string section)
      : os_(os), docs_(docs), describe_(describe), section_(std::move(section)) {}
  void Field(const char* name, double& v, double lo, double hi, const char* doc) override {
    Line(name, FormatDouble(v), "number in [" + FormatDouble(lo) + ", " + FormatDouble(hi) + "]",
         doc);
  }
  void Field(const char* name, int& v, int lo, int hi, const char* doc) override {
    Line(name, std::to_string(v),
         "integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", doc);
  }
  void Field(const char* name, uint64_t& v, const char* doc) override {
    Line(name, std::to_string(v), "unsigned integer", doc);
  }
  void Field(const char* name, bool& v, const char* doc) override {
    Line(name, v ? "true" : "false", "boolean", doc);
  }
  void Field(const char* name, std::string& v, const std::vector<std::string>& choices,
             const char* doc) override {
    Line(name, "\"" + v + "\"", choices.empty() ? "string" : "one of: " + Join(choices), doc);
  }

 private:
  void Line(const char* name, const std::string& value, const std::string& type, const char* doc) {
    if (describe_) {
      os_ << section_ << "." << name << " = " << value << "  (" << type << ")\n    " << doc << "\n";
    } else {
      os_ << "  " << name << ": " << value;
      if (docs_) os_ << "  # " << doc;
      os_ << "\n";
    }
  }
  std::ostringstream& os_;
  bool docs_, describe_;
  std::string section_;
};

}  // namespace

ConfigSection* ConfigSchema::FindSection(const std::string& name) {
  for (auto& s : sections_)
    if (s.name == name) return &s;
  return nullptr;
}

void ConfigSchema::ApplySet(const std::string& assignment) {
  const auto eq = assignment.find('=');
  const std::string key = assignment.substr(0, eq);
  if (eq == std::string::npos)
    throw ConfigError("--set '" + assignment + "': expected section.key=value");
  const auto dot = key.find('.');
  if (dot == std::string::npos)
    throw ConfigError("config key '" + key + "': expected section.key (e.g. arena.max_speed)");
  ConfigSection* section = FindSection(key.substr(0, dot));
  if (section == nullptr) throw ConfigError("unknown config key '" + key + "' (unknown section)");
  SetVisitor v(key, key.substr(dot + 1), assignment.substr(eq + 1));
  section->visit(v);
  if (!v.found()) throw ConfigError("unknown config key '" + key + "'");
}

void ConfigSchema::ApplyYamlText(const std::string& text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(origin + ": YAML syntax error: " + e.what());
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw ConfigError(origin + ": top level must be a map of sections");
  // A key that is a list or a map (`? [a, b]: 1`) has no text; as<string> would throw YAML's
  // own exception past every caller's ConfigError (found by tests/fuzz's fuzz_yaml).
  auto name = [&](const YAML::Node& key) {
    if (!key.IsScalar())
      throw ConfigError(origin + ": a key must be a plain name, not a list or map");
    return key.Scalar();
  };
  for (const auto& sec : root) {
    const std::string sname = name(sec.first);
    if (FindSection(sname) == nullptr)
      throw ConfigError(origin + ": unknown config section '" + sname + "'");
    if (sec.second.IsNull()) continue;
    if (!sec.second.IsMap())
      throw ConfigError(origin + ": config section '" + sname + "' must be a map");
    for (const auto& kv : sec.second) {
      const std::string key = sname + "." + name(kv.first);
      if (!kv.second.IsScalar())
        throw ConfigError(origin + ": config key '" + key + "' must be a scalar value");
      try {
        ApplySet(key + "=" + kv.second.Scalar());
      } catch (const ConfigError& e) {
        throw ConfigError(origin + ": " + e.what());
      }
    }
  }
}

void ConfigSchema::ApplyYamlFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot read config file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  ApplyYamlText(ss.str(), path);
}

void ConfigSchema::Validate() const {
  for (const auto& s : sections_)
    if (s.validate) s.validate();
}

std::string ConfigSchema::ToYaml(bool with_docs) const {
  std::ostringstream os;
  for (const auto& s : sections_) {
    os << s.name << ":\n";
    EmitVisitor v(os, with_docs, false, s.name);
    s.visit(v);
  }
  return os.str();
}

std::string ConfigSchema::Describe() const {
  std::ostringstream os;
  for (const auto& s : sections_) {
    EmitVisitor v(os, true, true, s.name);
    s.visit(v);
  }
  return os.str();
}

}  // namespace ddq
