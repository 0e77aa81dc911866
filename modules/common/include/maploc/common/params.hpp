#pragma once
// One description of every parameter struct (Drake's Serialize(Archive*) is the model). A struct
// lists each field once, with its name, unit, one line of doc and the admissible range:
//
//   struct RoadMclParams {
//     int num_particles = 1000;
//     ScaleModel scale_model = ScaleModel::kGgd;
//     WindowParams window;
//     template <typename A> void Serialize(A* a) {
//       a->Visit("num_particles", &num_particles, "-", "particles while tracking", params::AtLeast(1));
//       a->VisitEnum("scale_model", &scale_model, ScaleModelChoices(), "scale prior of mono VO");
//       a->VisitStruct("window", &window, "the trajectory window");
//     }
//   };
//
// Archives are classes with these three member templates; each does one job over the same list:
// read YAML strictly (runtime/params.hpp), check ranges (Check below), print value, default and
// unit (`--print-config`), record the effective values in the log's CONFIG. The core stays free
// of YAML and of the runtime: this header needs only the standard library.
//   template <typename T> void Visit(const char* name, T* value, const char* unit, const char* doc,
//                                    params::Range range = {});   // arithmetic, bool, std::string
//   template <typename E> void VisitEnum(const char* name, E* value, const params::Choices<E>& c,
//                                        const char* doc);
//   template <typename S> void VisitStruct(const char* name, S* nested, const char* doc);
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace maploc::params {

/// The admissible values of a numeric field: an interval with open or closed ends. NaN is never
/// admissible; an infinite value only where the interval reaches it.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;
  bool max_open = false;

  bool Contains(double v) const {
    if (std::isnan(v)) return false;
    if (min_open ? !(v > min) : !(v >= min)) return false;
    if (max_open ? !(v < max) : !(v <= max)) return false;
    return true;
  }
  bool Unbounded() const { return std::isinf(min) && min < 0 && std::isinf(max) && max > 0 && !min_open && !max_open; }
  /// "> 0", ">= 1", "[0, 1]", "(0, 1]", "any".
  std::string Str() const {
    std::ostringstream s;
    const bool lo = !(std::isinf(min) && min < 0), hi = !(std::isinf(max) && max > 0);
    if (lo && hi) s << (min_open ? "(" : "[") << min << ", " << max << (max_open ? ")" : "]");
    else if (lo) s << (min_open ? "> " : ">= ") << min;
    else if (hi) s << (max_open ? "< " : "<= ") << max;
    else s << "any";
    return s.str();
  }
};

inline Range Positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
inline Range NonNegative() { return {0.0, std::numeric_limits<double>::infinity(), false, false}; }
inline Range AtLeast(double v) { return {v, std::numeric_limits<double>::infinity(), false, false}; }
inline Range Above(double v) { return {v, std::numeric_limits<double>::infinity(), true, false}; }
inline Range Between(double lo, double hi) { return {lo, hi, false, false}; }
inline Range Fraction() { return Between(0.0, 1.0); }

/// The names of an enum's values, in the order they are documented.
template <typename E>
using Choices = std::vector<std::pair<const char*, E>>;

template <typename E>
const char* ChoiceName(const Choices<E>& c, E v) {
  for (const auto& [name, value] : c)
    if (value == v) return name;
  return "?";
}

/// Named settings of a struct where a paper's setting differs from the default (GTSAM's
/// LevenbergMarquardtParams::LegacyDefaults() is the model). A struct with presets declares
///   static std::vector<params::Preset<S>> Presets();
/// and a config section selects one with `preset: NAME`, applied before the section's other keys
/// (so a key next to it overrides the preset's value).
template <typename S>
struct Preset {
  const char* name;
  const char* doc;
  void (*apply)(S*);
};

template <typename S, typename = void>
struct HasPresets : std::false_type {};
template <typename S>
struct HasPresets<S, std::void_t<decltype(S::Presets())>> : std::true_type {};

/// Checks every field's range; the first violation as "path.key: value V, expected RANGE [unit]",
/// empty when all fields are admissible. Cross-field conditions stay with the struct.
class CheckArchive {
 public:
  explicit CheckArchive(std::string prefix = "") : prefix_(std::move(prefix)) {}

  template <typename T>
  void Visit(const char* name, T* value, const char* unit, const char*, Range range = {}) {
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      if (error_.empty() && !range.Contains(static_cast<double>(*value))) {
        std::ostringstream s;
        s << prefix_ << name << ": value " << *value << ", expected " << range.Str();
        if (unit && *unit && std::string(unit) != "-") s << " [" << unit << "]";
        error_ = s.str();
      }
    }
  }
  template <typename E>
  void VisitEnum(const char*, E*, const Choices<E>&, const char*) {}
  template <typename S>
  void VisitStruct(const char* name, S* nested, const char*) {
    CheckArchive child(prefix_ + name + ".");
    nested->Serialize(&child);
    if (error_.empty()) error_ = child.error_;
  }
  const std::string& Error() const { return error_; }

 private:
  std::string prefix_;
  std::string error_;
};

/// The first range violation of `p` (see CheckArchive), empty when every field is admissible.
template <typename S>
std::string Check(S p) {
  CheckArchive a;
  p.Serialize(&a);
  return a.Error();
}

}  // namespace maploc::params
