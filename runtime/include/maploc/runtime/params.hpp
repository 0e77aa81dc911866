#pragma once
// The strict YAML archive of the parameter structs (maploc/common/params.hpp): reads every field a
// struct lists from one section of the config, through ConfigNode, so an unknown key, a wrong type
// and an out-of-range value stop start-up naming the file, the key and what was expected, and
// every value (default or read) is recorded in the effective config (`--print-config`, CONFIG)
// with the struct's default, unit and doc as a comment: `num_particles: 500  # default 1000 [-] ...`.
// The default printed is the value the struct held before the key was read: its member
// initializer, or the preset's value when the section selects one.
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>
#include <type_traits>

#include "maploc/common/error.hpp"
#include "maploc/common/params.hpp"
#include "maploc/common/strings.hpp"
#include "maploc/runtime/config.hpp"

namespace maploc::runtime {

template <typename S>
void ReadParams(const ConfigNode& node, S* p);

class YamlReadArchive {
 public:
  explicit YamlReadArchive(ConfigNode node) : node_(std::move(node)) {}

  template <typename T>
  void Visit(const char* name, T* value, const char* unit, const char* doc, params::Range range = {}) {
    static_assert(std::is_arithmetic_v<T> || std::is_same_v<T, std::string> || IsList<T>::value,
                  "YamlReadArchive: a field is arithmetic, bool, std::string or a std::vector of "
                  "int, double or std::string (enums: VisitEnum)");
    node_.Describe(name, ParamDoc{FormatDefault(*value), unit ? unit : "", doc ? doc : ""});
    ReadValue(name, value);
    if constexpr (std::is_same_v<T, std::vector<int>> || std::is_same_v<T, std::vector<double>>) {
      for (const auto& x : *value) CheckRange(name, x, unit, range, "every element ");
    } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      CheckRange(name, *value, unit, range, "");
    }
  }

  template <typename E>
  void VisitEnum(const char* name, E* value, const params::Choices<E>& choices, const char* doc) {
    std::string names;
    std::vector<std::string> candidates;
    for (const auto& [n, v] : choices) {
      names += (names.empty() ? "" : ", ") + std::string(n);
      candidates.emplace_back(n);
    }
    const std::string def = params::ChoiceName(choices, *value);
    node_.Describe(name, ParamDoc{def, "", std::string(doc ? doc : "") + " (one of " + names + ")"});
    const std::string s = node_.Get(name, def);
    for (const auto& [n, v] : choices) {
      if (s == n) {
        *value = v;
        return;
      }
    }
    const std::string closest = ClosestName(s, candidates);
    throw Error(node_.Where(name) + ": expected one of " + names + ", got '" + PrintableExcerpt(s) + "'" +
                (closest.empty() ? "" : " (did you mean '" + closest + "'?)"));
  }

  template <typename S>
  void VisitStruct(const char* name, S* nested, const char* doc);

  /// A default as the effective YAML's comment shows it (shortest text that reads back exactly).
  template <typename T>
  static std::string FormatDefault(const T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      return v ? "true" : "false";
    } else if constexpr (std::is_same_v<T, std::string>) {
      return v;
    } else if constexpr (std::is_floating_point_v<T>) {
      return ShortestText(static_cast<double>(v));
    } else if constexpr (IsList<T>::value) {
      std::string out = "[";
      for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + FormatDefault(v[i]);
      return out + "]";
    } else {
      return FormatValue(v);
    }
  }

 private:
  template <typename T>
  struct IsList : std::false_type {};
  template <typename T>
  struct IsList<std::vector<T>>
      : std::bool_constant<std::is_same_v<T, int> || std::is_same_v<T, double> || std::is_same_v<T, std::string>> {};

  // The types ConfigNode reads as they are; other arithmetic types go through double or int64.
  template <typename T>
  void ReadValue(const char* name, T* value) {
    if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, std::string> || std::is_same_v<T, double> ||
                  std::is_same_v<T, int> || std::is_same_v<T, int64_t> || IsList<T>::value) {
      *value = node_.Get(name, *value);
    } else if constexpr (std::is_floating_point_v<T>) {
      *value = static_cast<T>(node_.Get(name, static_cast<double>(*value)));
    } else {
      const int64_t v = node_.Get(name, static_cast<int64_t>(*value));
      if (std::is_unsigned_v<T> && v < 0) throw Error(node_.Where(name) + ": expected a value >= 0, got " + std::to_string(v));
      *value = static_cast<T>(v);
    }
  }

  template <typename T>
  void CheckRange(const char* name, T v, const char* unit, const params::Range& range, const char* what) const {
    if (range.Contains(static_cast<double>(v))) return;
    std::string msg = node_.Where(name) + ": expected " + what + range.Str();
    if (unit && *unit && std::string(unit) != "-") msg += " [" + std::string(unit) + "]";
    throw Error(msg + ", got " + FormatValue(v));
  }

  template <typename T>
  static std::string FormatValue(T v) {
    std::ostringstream s;
    s << +v;
    return s.str();
  }
  ConfigNode node_;
};

/// Reads `*p` from `node` (a module's section or a nested mapping) field by field; keys absent
/// keep the struct's values. Throws maploc::Error naming the file and the key.
/// A struct with presets (params::Preset) also takes `preset: NAME`, applied first.
template <typename S>
void ReadParams(const ConfigNode& node, S* p) {
  if constexpr (params::HasPresets<S>::value) {
    std::string names;
    std::vector<std::string> candidates;
    for (const params::Preset<S>& preset : S::Presets()) {
      names += (names.empty() ? "" : ", ") + std::string(preset.name);
      candidates.emplace_back(preset.name);
    }
    node.Describe("preset", ParamDoc{"", "", "named setting applied before the keys below: one of " + names +
                                                 "; empty = the defaults"});
    const std::string name = node.Get("preset", std::string());
    if (!name.empty()) {
      bool found = false;
      for (const params::Preset<S>& preset : S::Presets()) {
        if (name == preset.name) {
          preset.apply(p);
          found = true;
          break;
        }
      }
      if (!found)
        throw Error(node.Where("preset") + ": unknown preset '" + PrintableExcerpt(name) + "', expected one of " + names +
                    " (did you mean '" + ClosestName(name, candidates) + "'?)");
    }
  }
  YamlReadArchive a(node);
  p->Serialize(&a);
}

template <typename S>
void YamlReadArchive::VisitStruct(const char* name, S* nested, const char* doc) {
  node_.Describe(name, ParamDoc{"", "", doc ? doc : ""});
  ReadParams(node_.Child(name), nested);
}

}  // namespace maploc::runtime
