// The parameter mechanism end to end: every parameter struct survives a YAML round trip through
// the strict archive (runtime/params.hpp), and the archive rejects an unknown key (with the
// closest key), a wrong type, an out-of-range value and an unknown preset, each naming file:line.
// Adding a struct to the round trip is one line in AllParams.
#include <catch2/catch.hpp>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <sstream>
#include <map>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/params.hpp"
#include "maploc/config_t.hpp"
#include "maploc/runtime/builtin_modules.hpp"
#include "maploc/runtime/config.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/runtime.hpp"
#include "camera_node.hpp"
#include "graph_node.hpp"
#include "landmarks_node.hpp"
#include "maploc/graph/builder.hpp"
#include "maploc/graph/solver.hpp"
#include "maploc/landmarks/odometry_buffer.hpp"
#include "maploc/landmarks/params.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/pathmap/pathmap_config.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/placerec/dird.hpp"
#include "maploc/placerec/logistic_fit.hpp"
#include "maploc/placerec/matcher.hpp"
#include "maploc/placerec/placedb.hpp"
#include "maploc/placerec/sad_baseline.hpp"
#include "maploc/sim/scenario.hpp"
#include "maploc/sim/sim_features.hpp"
#include "maploc/vo/camera_model.hpp"
#include "maploc/vo/mono_odometry.hpp"
#include "maploc/vo/stereo_odometry.hpp"
#include "vo_node.hpp"

namespace maploc {
namespace {

using runtime::ConfigNode;
using runtime::ReadParams;

// ---- a struct that uses every kind of field the protocol has ----------------------------------
enum class Weighting { kGaussian, kCauchy, kHuber };
const params::Choices<Weighting>& WeightingChoices() {
  static const params::Choices<Weighting> c = {
      {"gaussian", Weighting::kGaussian}, {"cauchy", Weighting::kCauchy}, {"huber", Weighting::kHuber}};
  return c;
}

struct ExampleWindowParams {
  double length_m = 150.0;
  int min_nodes = 3;
  template <typename A>
  void Serialize(A* a) {
    a->Visit("length_m", &length_m, "m", "trajectory kept for matching", params::Positive());
    a->Visit("min_nodes", &min_nodes, "-", "nodes before the window is used", params::AtLeast(1));
  }
};

struct ExampleParams {
  int num_particles = 1000;
  double sigma_m = 0.1;
  float gain = 0.25f;
  bool use_scale = true;
  std::string map_file = "maps/example.osm";
  Weighting weighting = Weighting::kCauchy;
  uint32_t seed = 7;
  int64_t budget_us = 20000;
  double inlier_fraction = 0.5;
  ExampleWindowParams window;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("num_particles", &num_particles, "-", "particles while tracking", params::AtLeast(1));
    a->Visit("sigma_m", &sigma_m, "m", "position noise per step", params::Positive());
    a->Visit("gain", &gain, "-", "blend of the new estimate", params::Fraction());
    a->Visit("use_scale", &use_scale, "-", "estimate the VO scale");
    a->Visit("map_file", &map_file, "", "OSM extract");
    a->VisitEnum("weighting", &weighting, WeightingChoices(), "robust weight of a residual");
    a->Visit("seed", &seed, "-", "random seed");
    a->Visit("budget_us", &budget_us, "us", "time budget per step", params::Positive());
    a->Visit("inlier_fraction", &inlier_fraction, "-", "inliers to accept", params::Fraction());
    a->VisitStruct("window", &window, "the trajectory window");
  }
  static std::vector<params::Preset<ExampleParams>> Presets() {
    return {{"paper_a", "the published setting: fewer particles, no scale estimation",
             [](ExampleParams* p) {
               p->num_particles = 500;
               p->use_scale = false;
             }}};
  }
};

// Every parameter struct of the project: add a core's struct here (and its header above).
using AllParams = std::tuple<
    ExampleParams, ExampleWindowParams,
    camera::CameraParams, camera::PanoCameraParams,
    vo::StereoParams, vo::MonoParams, vo::CameraModel, vo::VoNodeParams,
    placerec::DirdParams, placerec::MatcherParams, placerec::LogisticFitParams, placerec::PlaceDbBuildParams,
    placerec::PlaceDbFitParams, placerec::PatchSadParams,
    map::MapParams, map::OsmParams, map::ProjectionParams, map::RasterParams, map::PathMapParams,
    mcl::RoadMclParams, pathmap::PathMapConfig, pathmap::PathMapFilterParams, pathmap::PathMapWindowParams,
    pathmap::PathMapMclParams, pathmap::MeasurementParams, pathmap::PathIndexParams, pathmap::RouteParams,
    mcl::ScenarioParams, mcl::SimFeatureParams,
    landmarks::TrackerParams, landmarks::OdometryParams, landmarks::NodeParams,
    graph::BuilderParams, graph::SolverOptions, graph::GraphNodeParams>;

// ---- archives of the test ---------------------------------------------------------------------
template <typename T>
struct IsVector : std::false_type {};
template <typename T>
struct IsVector<std::vector<T>> : std::true_type {};

template <typename T>
std::string ExactText(T v) {
  if constexpr (IsVector<T>::value) {
    std::string out = "[";
    for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + ExactText(v[i]);
    return out + "]";
  } else if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else if constexpr (std::is_same_v<T, std::string>) {
    return "'" + v + "'";
  } else {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    return std::string(buf, r.ptr);
  }
}

/// Each field's value as exact text, keyed by its dotted path.
class TextArchive {
 public:
  explicit TextArchive(std::string prefix = "") : prefix_(std::move(prefix)) {}
  template <typename T>
  void Visit(const char* name, T* value, const char*, const char*, params::Range = {}) {
    values[prefix_ + name] = ExactText(*value);
  }
  template <typename E>
  void VisitEnum(const char* name, E* value, const params::Choices<E>& c, const char*) {
    values[prefix_ + name] = params::ChoiceName(c, *value);
  }
  template <typename S>
  void VisitStruct(const char* name, S* nested, const char*) {
    TextArchive child(prefix_ + name + ".");
    nested->Serialize(&child);
    values.insert(child.values.begin(), child.values.end());
  }
  std::map<std::string, std::string> values;

 private:
  std::string prefix_;
};

template <typename S>
std::map<std::string, std::string> Text(S p) {
  TextArchive a;
  p.Serialize(&a);
  return a.values;
}

/// Moves every field to another admissible value (so a field the YAML lost cannot pass as its
/// default); a third of a unit away for floating point, so the printed precision is exercised.
class PerturbArchive {
 public:
  template <typename T>
  void Visit(const char*, T* value, const char*, const char*, params::Range range = {}) {
    if constexpr (IsVector<T>::value) {
      // A list gets one more element (an admissible one), so a lost or truncated list shows.
      typename T::value_type extra = value->empty() ? typename T::value_type{} : value->back();
      Perturb(&extra, range);
      value->push_back(extra);
    } else {
      Perturb(value, range);
    }
  }

  template <typename T>
  static void Perturb(T* value, const params::Range& range) {
    if constexpr (std::is_same_v<T, bool>) {
      *value = !*value;
    } else if constexpr (std::is_same_v<T, std::string>) {
      *value += "_2";
    } else {
      const double v = static_cast<double>(*value);
      const double third = 1.0 / 3.0;
      for (double c : {v + third, v - third, v * 0.5, v + 1, v - 1, v * 2, 0.5 * (range.min + range.max)}) {
        if (std::is_integral_v<T>) c = std::round(c);
        if (!range.Contains(c) || c == v || c < static_cast<double>(std::numeric_limits<T>::lowest()) ||
            c > static_cast<double>(std::numeric_limits<T>::max()))
          continue;
        *value = static_cast<T>(c);
        return;
      }
    }
  }
  template <typename E>
  void VisitEnum(const char*, E* value, const params::Choices<E>& c, const char*) {
    for (size_t i = 0; i < c.size(); ++i)
      if (c[i].second == *value) {
        *value = c[(i + 1) % c.size()].second;
        return;
      }
  }
  template <typename S>
  void VisitStruct(const char*, S* nested, const char*) {
    nested->Serialize(this);
  }
};

/// The YAML with every `  # ...` comment removed (comments carry the defaults, which differ).
std::string WithoutComments(const std::string& yaml) {
  std::istringstream in(yaml);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.find("  #")) + "\n";
  return out;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

/// A module whose parameters are one struct read through ReadParams.
class ParamsModule : public runtime::Module {
 public:
  void Configure(const ConfigNode& cfg) override { ReadParams(cfg.Child("filter"), &p_); }
  void Connect(runtime::Ports& ports) override { ports.SetPeriodic(10.0); }
  runtime::StepStatus Step(const runtime::StepContext&) noexcept override { return runtime::StepStatus::kIdle; }

 private:
  ExampleParams p_;
};

}  // namespace

// Read a struct (every field moved off its default) from an empty section, print the effective
// YAML, read that back into a default struct: every field equal, and the values print alike.
TEMPLATE_LIST_TEST_CASE("every parameter struct round-trips through the effective YAML", "[params]", AllParams) {
  TestType written;
  PerturbArchive perturb;
  written.Serialize(&perturb);
  REQUIRE(Text(written) != Text(TestType{}));
  REQUIRE(params::Check(written).empty());

  const ConfigNode first = ConfigNode::FromString("section: {}\n", "defaults.yaml");
  ReadParams(first.Child("section"), &written);
  const std::string yaml = first.EffectiveYaml();

  const ConfigNode second = ConfigNode::FromString(yaml, "effective.yaml");
  TestType read;
  ReadParams(second.Child("section"), &read);
  REQUIRE_NOTHROW(second.CheckAllUsed());  // every key printed is a key the struct reads
  INFO(yaml);
  CHECK(Text(read) == Text(written));
  CHECK(WithoutComments(second.EffectiveYaml()) == WithoutComments(yaml));
}

TEST_CASE("the effective YAML shows value and default and unit and doc of each field", "[params]") {
  const ConfigNode cfg = ConfigNode::FromString("mcl:\n  num_particles: 500\n", "cfg.yaml");
  ExampleParams p;
  ReadParams(cfg.Child("mcl"), &p);
  CHECK(p.num_particles == 500);
  const std::string yaml = cfg.EffectiveYaml();
  INFO(yaml);
  CHECK(yaml.find("num_particles: 500  # default 1000 [-] particles while tracking\n") != std::string::npos);
  CHECK(yaml.find("sigma_m: 0.1") != std::string::npos);
  CHECK(yaml.find("# default 0.1 [m] position noise per step\n") != std::string::npos);
  CHECK(yaml.find("weighting: cauchy  # default cauchy robust weight of a residual (one of gaussian, cauchy, huber)") !=
        std::string::npos);
  CHECK(yaml.find("window:  # the trajectory window\n    length_m: 150  # default 150 [m]") != std::string::npos);
  CHECK(yaml.find("map_file: maps/example.osm  # default maps/example.osm OSM extract\n") != std::string::npos);
  // Values read with plain Get print as before, without a comment.
  const ConfigNode plain = ConfigNode::FromString("bus:\n  url: memq://\n", "cfg.yaml");
  plain.Child("bus").Get("url", std::string());
  CHECK(plain.EffectiveYaml() == "bus:\n  url: memq://\n");
}

TEST_CASE("a preset applies before the keys next to it and the print shows it", "[params]") {
  const ConfigNode cfg = ConfigNode::FromString("mcl:\n  preset: paper_a\n  num_particles: 800\n", "cfg.yaml");
  ExampleParams p;
  ReadParams(cfg.Child("mcl"), &p);
  CHECK(p.num_particles == 800);  // the key next to the preset wins
  CHECK_FALSE(p.use_scale);       // from the preset
  CHECK(p.sigma_m == 0.1);        // untouched by either
  const std::string yaml = cfg.EffectiveYaml();
  INFO(yaml);
  CHECK(yaml.find("preset: paper_a  # ") != std::string::npos);
  CHECK(yaml.find("one of paper_a") != std::string::npos);
  // The default shown is the preset's value: what the key changed.
  CHECK(yaml.find("num_particles: 800  # default 500 [-]") != std::string::npos);
  CHECK(yaml.find("use_scale: false  # default false [-]") != std::string::npos);
  // The printed config selects the same preset when read back.
  const ConfigNode back = ConfigNode::FromString(yaml, "effective.yaml");
  ExampleParams q;
  ReadParams(back.Child("mcl"), &q);
  CHECK(Text(q) == Text(p));
}

TEST_CASE("the archive rejects bad values naming file:line and the key and what was expected", "[params]") {
  auto read = [](const std::string& yaml) {
    return ErrorOf([&] {
      const ConfigNode cfg = ConfigNode::FromString(yaml, "cfg.yaml");
      ExampleParams p;
      ReadParams(cfg.Child("mcl"), &p);
      cfg.CheckAllUsed();
    });
  };
  SECTION("unknown key, with the closest key") {
    CHECK(read("mcl:\n  sigma_m: 0.2\n  num_particle: 3\n") ==
          "cfg.yaml:3: unknown key 'mcl.num_particle' (did you mean 'mcl.num_particles'?)");
    CHECK(read("mcl:\n  window:\n    lenght_m: 3\n") ==
          "cfg.yaml:3: unknown key 'mcl.window.lenght_m' (did you mean 'mcl.window.length_m'?)");
  }
  SECTION("wrong type") {
    CHECK(read("mcl:\n  num_particles: many\n") == "cfg.yaml:2: mcl.num_particles: expected an integer, got 'many'");
    CHECK(read("mcl:\n\n  use_scale: 3\n") == "cfg.yaml:3: mcl.use_scale: expected true or false, got '3'");
    CHECK(read("mcl:\n  window: 3\n") == "cfg.yaml:2: mcl.window: expected a mapping of keys");
  }
  SECTION("out of range") {
    CHECK(read("mcl:\n  num_particles: 0\n") == "cfg.yaml:2: mcl.num_particles: expected >= 1, got 0");
    CHECK(read("mcl:\n  sigma_m: -1\n") == "cfg.yaml:2: mcl.sigma_m: expected > 0 [m], got -1");
    CHECK(read("mcl:\n  seed: -1\n") == "cfg.yaml:2: mcl.seed: expected a value >= 0, got -1");
  }
  SECTION("unknown enum value and unknown preset, with the closest name") {
    CHECK(read("mcl:\n  weighting: hubber\n") ==
          "cfg.yaml:2: mcl.weighting: expected one of gaussian, cauchy, huber, got 'hubber' (did you mean 'huber'?)");
    CHECK(read("mcl:\n  preset: paper_b\n") ==
          "cfg.yaml:2: mcl.preset: unknown preset 'paper_b', expected one of paper_a (did you mean 'paper_a'?)");
  }
}

TEST_CASE("param overrides set values as if the file had them", "[params]") {
  ConfigNode cfg = ConfigNode::FromString("mcl:\n  num_particles: 800\n  window:\n    min_nodes: 4\n", "cfg.yaml");
  cfg.ApplyOverrides({"mcl.num_particles=500", "mcl.window.length_m=75.5", "mcl.weighting=huber", "mcl.seed=1",
                      "mcl.seed=2"});
  ExampleParams p;
  ReadParams(cfg.Child("mcl"), &p);
  REQUIRE_NOTHROW(cfg.CheckAllUsed());
  CHECK(p.num_particles == 500);
  CHECK(p.window.length_m == 75.5);
  CHECK(p.window.min_nodes == 4);  // the file's value next to an override stays
  CHECK(p.weighting == Weighting::kHuber);
  CHECK(p.seed == 2u);  // the last override of a path wins
  CHECK(cfg.EffectiveYaml().find("num_particles: 500  # default 1000") != std::string::npos);

  // Other tools build their config from overrides alone.
  const ConfigNode only = ConfigNode::FromOverrides({"mcl.sigma_m=0.3"});
  ExampleParams q;
  ReadParams(only.Child("mcl"), &q);
  CHECK(q.sigma_m == 0.3);
}

TEST_CASE("param override errors name --param and the path", "[params]") {
  auto run = [](const std::vector<std::string>& overrides) {
    return ErrorOf([&] {
      ConfigNode cfg = ConfigNode::FromString("mcl:\n  num_particles: 800\n  name: x\n", "cfg.yaml");
      cfg.ApplyOverrides(overrides);
      ExampleParams p;
      const ConfigNode mcl = cfg.Child("mcl");
      ReadParams(mcl, &p);
      mcl.Get("name", std::string());
      cfg.CheckAllUsed();
    });
  };
  CHECK(run({"mcl.num_particle=5"}) ==
        "--param mcl.num_particle=5: unknown key 'mcl.num_particle' (did you mean 'mcl.num_particles'?)");
  CHECK(run({"mcl.windw.length_m=5"}) ==
        "--param mcl.windw.length_m=5: unknown key 'mcl.windw' (did you mean 'mcl.window'?)");
  CHECK(run({"mcl.num_particles=many"}) == "--param mcl.num_particles: expected an integer, got 'many'");
  CHECK(run({"mcl.num_particles=0"}) == "--param mcl.num_particles: expected >= 1, got 0");
  CHECK(run({"mcl.name.x=1"}) == "--param mcl.name.x=1: mcl.name is not a mapping in cfg.yaml");
  CHECK(run({"mcl.num_particles"}).rfind("--param mcl.num_particles: expected PATH=VALUE", 0) == 0);
  CHECK(run({"mcl..num_particles=3"}).rfind("--param mcl..num_particles=3: expected PATH=VALUE", 0) == 0);
  CHECK(run({"mcl.num_particles="}).rfind("--param mcl.num_particles=: expected PATH=VALUE", 0) == 0);
}

}  // namespace maploc

namespace maploc {
TEST_CASE("the log's CONFIG records the effective YAML that --print-config prints", "[params]") {
  runtime::RegisterBuiltinModules();
  runtime::RegisterModule("params_example", "ReadParams in a module (test)",
                          [] { return std::make_unique<ParamsModule>(); });
  ConfigNode cfg = ConfigNode::FromString(
      "bus: {url: 'memq://'}\n"
      "modules:\n"
      "  ping: {count: 5, rate_hz: 100}\n"
      "  example:\n"
      "    type: params_example\n"
      "    filter: {preset: paper_a}\n",
      "chain.yaml");
  cfg.ApplyOverrides({"modules.example.filter.window.length_m=80"});
  runtime::Runtime rt(cfg, false);
  const std::string printed = rt.EffectiveYaml();
  INFO(printed);
  CHECK(printed.find("preset: paper_a") != std::string::npos);
  CHECK(printed.find("num_particles: 500  # default 500 [-] particles while tracking") != std::string::npos);
  CHECK(printed.find("length_m: 80  # default 150 [m]") != std::string::npos);
  CHECK(printed.find("count: 5\n") != std::string::npos);  // plain Get: no comment

  runtime::RunOptions opt;
  opt.mode = runtime::RunOptions::Mode::kLockstep;
  opt.record_path = std::string(MAPLOC_BINARY_DIR) + "/tests/params_config.lcm";
  opt.progress = false;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  runtime::LogReader log(opt.record_path);
  runtime::LogEvent ev;
  int configs = 0;
  while (log.Next(&ev)) {
    if (ev.channel != "CONFIG") continue;
    maploc::config_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    CHECK(m.yaml == printed);
    CHECK(m.source_file == "chain.yaml");
    ++configs;
  }
  CHECK(configs == 1);
}
}  // namespace maploc
