// The configuration `maploc eval` runs the modules with: the setup's YAML (config/kitti_stereo.yaml
// or config/pathmap.yaml), set to the generated drive (map, seed, features), plus the second mcl
// instances the evaluation compares against (the UGD baseline, --mode both), then --param.
#include <algorithm>

#include <yaml-cpp/yaml.h>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/pathmap_config.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/common/strings.hpp"
#include "mcl_tools.hpp"

namespace maploc::mcl {
namespace {

// Every leaf under `node` as "prefix.key=value" (values as YAML text, sequences in flow style).
void Flatten(const YAML::Node& node, const std::string& prefix, std::vector<std::string>* out) {
  if (node.IsMap()) {
    for (const auto& kv : node) Flatten(kv.second, prefix + "." + kv.first.as<std::string>(), out);
    return;
  }
  YAML::Emitter e;
  e << YAML::Flow << node;
  out->push_back(prefix + "=" + e.c_str());
}

// The first module instance of type `mcl` (type defaults to the instance name).
std::string MainMclInstance(const runtime::ConfigNode& modules, const std::string& file) {
  for (const std::string& name : modules.Keys())
    if (modules.Child(name).Get("type", name) == "mcl") return name;
  throw Error(file + ": no module of type mcl (the filter to evaluate)");
}

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

std::vector<std::string> RouteEvalParams(const std::vector<std::string>& params, const EvalInstances& inst) {
  std::vector<std::string> out;
  for (const std::string& kv : params) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--param '" + kv + "': expected PATH=VALUE");
    const std::string path = kv.substr(0, eq), value = kv.substr(eq + 1);
    const auto dot = path.find('.');
    const std::string head = path.substr(0, dot);
    if (head == "modules" || head == "bus") {
      out.push_back(kv);
      // The UGD baseline is the main filter with another scale model: it follows its keys.
      const std::string main_prefix = "modules." + inst.ugd_of + ".";
      if (!inst.ugd.empty() && path.rfind(main_prefix, 0) == 0) {
        const std::string rest = path.substr(main_prefix.size());
        if (rest != "pose_channel" && rest != "particles_channel" && rest != "particles_out")
          out.push_back("modules." + inst.ugd + "." + rest + "=" + value);
      }
      continue;
    }
    if (dot == std::string::npos || (head != "road" && head != "pathmap"))
      throw Error("--param '" + kv + "': expected a config path (modules.mcl.road.num_particles=500) or the short "
                  "form road.KEY=V / pathmap.KEY=V (every mcl instance running that filter)");
    bool any = false;
    for (size_t i = 0; i < inst.names.size(); ++i) {
      if (inst.filters[i] != head) continue;
      out.push_back("modules." + inst.names[i] + "." + path + "=" + value);
      any = true;
    }
    if (!any) throw Error("--param '" + kv + "': no mcl instance of this run uses the " + head + " filter");
  }
  return out;
}

namespace {

// Collects the instances and the overrides of one evaluation run.
class EvalConfigBuilder {
 public:
  EvalConfigBuilder(const EvalConfigRequest& q, EvalInstances* in) : q_(q), in_(*in) {}

  std::vector<std::string>& overrides() { return ov_; }

  // An mcl instance on the drive: its map, the run's seed and (paper B) the scenario's features.
  void AddInstance(const std::string& name, const std::string& filter, const std::string& channel) {
    in_.names.push_back(name);
    in_.filters.push_back(filter);
    in_.channels.push_back(channel);
    ov_.push_back("modules." + name + ".osm=" + q_.osm);
    if (q_.init_pose) {
      const std::string ip = "modules." + name + ".init_pose.";
      ov_.push_back(ip + "enabled=true");
      ov_.push_back(ip + "x=" + ShortestText(q_.init_x));
      ov_.push_back(ip + "y=" + ShortestText(q_.init_y));
      ov_.push_back(ip + "heading_deg=" + ShortestText(q_.init_heading_deg));
      ov_.push_back(ip + "sigma_m=" + ShortestText(q_.init_sigma_m));
      ov_.push_back(ip + "heading_sigma_deg=" + ShortestText(q_.init_heading_sigma_deg));
    }
    const std::string s = std::to_string(q_.seed);
    if (filter == "road") {
      ov_.push_back("modules." + name + ".road.seed=" + s);
    } else {
      ov_.push_back("modules." + name + ".pathmap.window.road.seed=" + s);
      ov_.push_back("modules." + name + ".pathmap.pose.mcl.seed=" + s);
      // Paper B's map = the features the scenario's landmarks come from ("" = the OSM's).
      ov_.push_back("modules." + name + ".pathmap.features_csv=\"" + q_.features_csv + "\"");
    }
  }

  // A second mcl instance with its own output channels (nothing of it is in the file).
  void DeclareInstance(const std::string& name, const std::string& filter, const std::string& suffix) {
    ov_.push_back("modules." + name + ".type=mcl");
    ov_.push_back("modules." + name + ".filter=" + filter);
    ov_.push_back("modules." + name + ".pose_channel=POSE_MCL_" + suffix);
    ov_.push_back("modules." + name + ".particles_channel=PARTICLES_" + suffix);
    ov_.push_back("modules." + name + ".particles_out=0");
  }

  // The UGD baseline (Fig. 2): the road instance's section (from the file when it has one) with
  // the uniform scale prior.
  void AddUgd(const std::string& road_instance) {
    in_.ugd = road_instance + "_ugd";
    in_.ugd_of = road_instance;
    const YAML::Node doc = YAML::LoadFile(q_.config_path);
    if (doc["modules"] && doc["modules"][road_instance]) Flatten(doc["modules"][road_instance], "modules." + in_.ugd, &ov_);
    DeclareInstance(in_.ugd, "road", "UGD");
    AddInstance(in_.ugd, "road", "POSE_MCL_UGD");
    ov_.push_back("modules." + in_.ugd + ".road.scale_model=ugd");
    in_.ugd_index = static_cast<int>(in_.names.size()) - 1;
  }

  // The graph's map features follow the scenario's too (its osm key gives their projection).
  void GraphOverrides(const runtime::ConfigNode& modules) {
    for (const std::string& name : modules.Keys()) {
      const runtime::ConfigNode m = modules.Child(name);
      if (m.Get("type", name) != "graph") continue;
      if (m.Has("osm")) ov_.push_back("modules." + name + ".osm=" + q_.osm);
      if (m.Has("features_csv")) ov_.push_back("modules." + name + ".features_csv=\"" + q_.features_csv + "\"");
    }
  }

 private:
  const EvalConfigRequest& q_;
  EvalInstances& in_;
  std::vector<std::string> ov_;
};

// The evaluator's references from the effective parameters (read on a copy of the document):
// the first filter's window length (mono scale), paper B's engine, the table names.
void ReadReferences(const EvalConfigRequest& q, EvalConfig* ec) {
  EvalInstances& in = ec->instances;
  runtime::ConfigNode probe = runtime::ConfigNode::LoadFile(q.config_path);
  probe.ApplyOverrides(ec->overrides);
  const runtime::ConfigNode modules = probe.Child("modules");
  if (in.filters[0] == "road") {
    RoadMclParams rp;
    runtime::ReadParams(modules.Child(in.names[0]).Child("road"), &rp);
    ec->scale_window_m = rp.window_length_m;
  }
  for (size_t i = 0; i < in.names.size(); ++i) {
    if (in.filters[i] != "pathmap") continue;
    pathmap::PathMapConfig pm;
    runtime::ReadParams(modules.Child(in.names[i]).Child("pathmap"), &pm);
    if (i == 0) ec->scale_window_m = pm.window.road.window_length_m;
    ec->pathmap_engine = params::ChoiceName(pathmap::PathMapEngineChoices(), pm.engine);
  }
  for (size_t i = 0; i < in.names.size(); ++i) {
    std::string n = in.filters[i];
    if (n == "road" && q.mono) n = static_cast<int>(i) == in.ugd_index ? "road (UGD baseline)" : "road (GGD)";
    if (n == "pathmap" && ec->pathmap_engine != "window") n = "pathmap (" + ec->pathmap_engine + " engine)";
    in.labels.push_back(n);
  }
  probe.MarkAllKnown();
}

}  // namespace

EvalConfig BuildEvalConfig(const EvalConfigRequest& q) {
  EvalConfig ec;
  ec.file = q.config_path;
  // An inspection copy: what the file says, read without marking the run's document.
  const runtime::ConfigNode file = runtime::ConfigNode::LoadFile(q.config_path);
  const runtime::ConfigNode modules = file.Child("modules");
  EvalInstances& in = ec.instances;
  in.main = MainMclInstance(modules, q.config_path);
  const std::string main_filter = modules.Child(in.main).Get("filter", std::string("road"));
  if (!q.mode.empty() && q.mode != "both" && q.mode != main_filter)
    throw Error("--mode " + q.mode + ": " + q.config_path + " runs modules." + in.main + ".filter: " + main_filter +
                " (give --mode " + main_filter + ", both, or the setup's config)");
  const std::string main_channel = modules.Child(in.main).Get("pose_channel", std::string("POSE_MCL"));
  EvalConfigBuilder b(q, &in);
  // --mode both: the other filter as a second instance. The road filter is listed first either
  // way (the tables and RESULT: paper A's filter, then paper B's).
  std::string road_instance = main_filter == "road" ? in.main : "";
  if (q.mode == "both") {
    const std::string other = main_filter == "road" ? "pathmap" : "road";
    const std::string other_name = in.main + "_" + other;
    b.DeclareInstance(other_name, other, Upper(other));
    if (other == "road") b.AddInstance(other_name, other, "POSE_MCL_ROAD");
    b.AddInstance(in.main, main_filter, main_channel);
    if (other == "pathmap") b.AddInstance(other_name, other, "POSE_MCL_PATHMAP");
    if (other == "road") road_instance = other_name;
  } else {
    b.AddInstance(in.main, main_filter, main_channel);
  }
  if (q.mono && q.ugd && !road_instance.empty()) b.AddUgd(road_instance);
  b.GraphOverrides(modules);
  file.MarkAllKnown();
  for (const std::string& kv : RouteEvalParams(q.params, in)) b.overrides().push_back(kv);
  ec.overrides = b.overrides();
  ec.cfg = runtime::ConfigNode::LoadFile(q.config_path);
  ec.cfg.ApplyOverrides(ec.overrides);
  ReadReferences(q, &ec);
  return ec;
}

}  // namespace maploc::mcl
