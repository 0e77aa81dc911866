// The configuration `maploc eval` runs the modules with: the setup's YAML (config/kitti_stereo.yaml
// or config/pathmap.yaml), set to the generated drive (map, seed, features), plus the second mcl
// instances the evaluation compares against (the UGD baseline, --mode both), then --param.
#include <algorithm>

#include <yaml-cpp/yaml.h>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/pathmap_config.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/runtime/params.hpp"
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
  std::vector<std::string> ov;
  auto add_instance = [&](const std::string& name, const std::string& filter, const std::string& channel) {
    in.names.push_back(name);
    in.filters.push_back(filter);
    in.channels.push_back(channel);
    ov.push_back("modules." + name + ".osm=" + q.osm);
    const std::string s = std::to_string(q.seed);
    if (filter == "road") {
      ov.push_back("modules." + name + ".road.seed=" + s);
    } else {
      ov.push_back("modules." + name + ".pathmap.window.road.seed=" + s);
      ov.push_back("modules." + name + ".pathmap.pose.mcl.seed=" + s);
      // Paper B's map = the features the scenario's landmarks come from ("" = the OSM's).
      ov.push_back("modules." + name + ".pathmap.features_csv=\"" + q.features_csv + "\"");
    }
  };
  // --mode both: the other filter as a second instance. The road filter is listed first either
  // way (the tables and RESULT: paper A's filter, then paper B's).
  const std::string main_channel = modules.Child(in.main).Get("pose_channel", std::string("POSE_MCL"));
  std::string other_name;
  if (q.mode == "both") {
    const std::string other = main_filter == "road" ? "pathmap" : "road";
    other_name = in.main + "_" + other;
    ov.push_back("modules." + other_name + ".type=mcl");
    ov.push_back("modules." + other_name + ".filter=" + other);
    ov.push_back("modules." + other_name + ".pose_channel=POSE_MCL_" + Upper(other));
    ov.push_back("modules." + other_name + ".particles_channel=PARTICLES_" + Upper(other));
    ov.push_back("modules." + other_name + ".particles_out=0");
    if (other == "road") add_instance(other_name, other, "POSE_MCL_" + Upper(other));
    add_instance(in.main, main_filter, main_channel);
    if (other == "pathmap") add_instance(other_name, other, "POSE_MCL_" + Upper(other));
  } else {
    add_instance(in.main, main_filter, main_channel);
  }
  const std::string road_instance = main_filter == "road" ? in.main : other_name;
  if (q.mono && q.ugd && (main_filter == "road" || q.mode == "both")) {
    // The UGD baseline (Fig. 2): the road filter's section with the uniform scale prior.
    in.ugd = road_instance + "_ugd";
    in.ugd_of = road_instance;
    const YAML::Node doc = YAML::LoadFile(q.config_path);
    if (road_instance == in.main && doc["modules"] && doc["modules"][in.main])
      Flatten(doc["modules"][in.main], "modules." + in.ugd, &ov);
    ov.push_back("modules." + in.ugd + ".type=mcl");
    ov.push_back("modules." + in.ugd + ".filter=road");
    ov.push_back("modules." + in.ugd + ".pose_channel=POSE_MCL_UGD");
    ov.push_back("modules." + in.ugd + ".particles_channel=PARTICLES_UGD");
    ov.push_back("modules." + in.ugd + ".particles_out=0");
    add_instance(in.ugd, "road", "POSE_MCL_UGD");
    ov.push_back("modules." + in.ugd + ".road.scale_model=ugd");
    in.ugd_index = static_cast<int>(in.names.size()) - 1;
  }
  // The graph's map features follow the scenario's too (its osm key gives their projection).
  for (const std::string& name : modules.Keys()) {
    const runtime::ConfigNode m = modules.Child(name);
    if (m.Get("type", name) != "graph") continue;
    if (m.Has("osm")) ov.push_back("modules." + name + ".osm=" + q.osm);
    if (m.Has("features_csv")) ov.push_back("modules." + name + ".features_csv=\"" + q.features_csv + "\"");
  }
  file.MarkAllKnown();
  for (const std::string& kv : RouteEvalParams(q.params, in)) ov.push_back(kv);
  ec.overrides = ov;
  ec.cfg = runtime::ConfigNode::LoadFile(q.config_path);
  ec.cfg.ApplyOverrides(ov);
  // The main filter's effective parameters, for the evaluator's references (read on a copy).
  runtime::ConfigNode probe = runtime::ConfigNode::LoadFile(q.config_path);
  probe.ApplyOverrides(ov);
  const runtime::ConfigNode mc = probe.Child("modules").Child(in.names[0]);
  if (in.filters[0] == "road") {
    RoadMclParams rp;
    runtime::ReadParams(mc.Child("road"), &rp);
    ec.scale_window_m = rp.window_length_m;
  }
  for (size_t i = 0; i < in.names.size(); ++i) {
    if (in.filters[i] != "pathmap") continue;
    pathmap::PathMapConfig pm;
    runtime::ReadParams(probe.Child("modules").Child(in.names[i]).Child("pathmap"), &pm);
    if (i == 0) ec.scale_window_m = pm.window.road.window_length_m;
    ec.pathmap_engine = params::ChoiceName(pathmap::PathMapEngineChoices(), pm.engine);
  }
  for (size_t i = 0; i < in.names.size(); ++i) {
    std::string n = in.filters[i];
    if (n == "road" && q.mono) n = static_cast<int>(i) == in.ugd_index ? "road (UGD baseline)" : "road (GGD)";
    if (n == "pathmap" && ec.pathmap_engine != "window") n = "pathmap (" + ec.pathmap_engine + " engine)";
    in.labels.push_back(n);
  }
  probe.MarkAllKnown();
  return ec;
}

}  // namespace maploc::mcl
