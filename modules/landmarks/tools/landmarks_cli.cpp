// Commands of the landmarks module: `maploc landmarks eval`, `maploc bench landmarks`; registers
// the `landmarks` node.
#include <memory>

#include <cstdio>

#include "landmarks_bench.hpp"
#include "landmarks_eval.hpp"
#include "landmarks_node.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/map/map.hpp"
#include "maploc/runtime/cli.hpp"
#include "maploc/runtime/config.hpp"

namespace maploc {
namespace {

struct EvalCliOptions {
  landmarks::EvalOptions eval;
  std::string features_csv;
  std::string osm_path;
  std::string config_path;
  double detection_prob = -1, clutter_density = -1, max_range_m = -1, extra_motion_sigma_rel = -1;
};

int RunEval(const EvalCliOptions& o) {
  landmarks::NodeParams params;
  if (!o.config_path.empty()) {
    const runtime::ConfigNode cfg = runtime::ConfigNode::LoadFile(o.config_path);
    params = landmarks::ReadNodeParams(cfg);
    cfg.CheckAllUsed();
  }
  if (o.detection_prob >= 0) params.tracker.detection_prob = o.detection_prob;
  if (o.clutter_density >= 0) params.tracker.clutter_density = o.clutter_density;
  if (o.max_range_m >= 0) params.tracker.max_range_m = o.max_range_m;
  if (o.extra_motion_sigma_rel >= 0) params.tracker.extra_motion_sigma_rel = o.extra_motion_sigma_rel;
  std::string why;
  if (!params.tracker.Validate(&why)) throw Error("tracker parameters: " + why);
  std::vector<landmarks::TruthFeature> features;
  if (!o.features_csv.empty() && !o.osm_path.empty()) {
    // A map feature CSV (map::ReadFeatureCsv: lat_deg,lon_deg or x_m,y_m, e.g. the simulated
    // data/sim_features/XX.csv) in the map frame of `maploc scenario` on that extract.
    const map::Map m = map::Map::Compile(o.osm_path, map::MapParams{});
    for (const map::MapFeature& f : map::ReadFeatureCsv(o.features_csv, m.projection(), 1.0))
      features.push_back({f.p_map, -1});
  } else if (!o.features_csv.empty()) {
    features = landmarks::ReadTruthFeatures(o.features_csv);
  } else if (!o.osm_path.empty()) {
    // The map frame of `maploc scenario`: default map parameters on the drive's OSM extract.
    const map::Map m = map::Map::Compile(o.osm_path, map::MapParams{});
    for (const map::MapFeature& f : m.features().features()) features.push_back({f.p_map, -1});
  } else {
    throw Error("need --features CSV or --osm FILE for the true landmark positions");
  }
  const landmarks::EvalResult r = landmarks::EvaluateLog(o.eval, params, features);
  std::printf("maploc landmarks eval: %s, %zu true features, P_D %.2f, clutter %.4g/m^2, range %.0f m, "
              "extra motion sigma %.3g m/m\n",
              o.eval.log_path.c_str(), features.size(), params.tracker.detection_prob,
              params.tracker.clutter_density, params.tracker.max_range_m, params.tracker.extra_motion_sigma_rel);
  std::printf("%-28s %12s\n", "metric", "value");
  std::printf("%-28s %12lld\n", "scans", static_cast<long long>(r.scans));
  std::printf("%-28s %12lld\n", "scans without truth", static_cast<long long>(r.scans_no_truth));
  std::printf("%-28s %12.2f\n", "confirmed tracks per scan", r.mean_confirmed);
  std::printf("%-28s %12.3f\n", "precision (track samples)", r.precision);
  std::printf("%-28s %12.3f\n", "recall (features in range)", r.recall);
  std::printf("%-28s %12.1f\n", "  detection range [m]", r.detection_range_m);
  std::printf("%-28s %12.3f\n", "rmse matched [m]", r.rmse_m);
  std::printf("%-28s %12.2f\n", "mean NEES (2 expected)", r.mean_nees);
  std::printf("%-28s %12.3f\n", "share NEES < 9.21 (0.99)", r.frac_nees_99);
  std::printf("%-28s %12d\n", "distinct true tracks", r.distinct_true);
  std::printf("%-28s %12d\n", "distinct false tracks", r.distinct_false);
  std::printf("%-28s %12.1f\n", "step p50 [us]", r.step_p50_us);
  std::printf("%-28s %12.1f\n", "step p99 [us]", r.step_p99_us);
  std::printf("%-28s %12lld\n", "invalid detections", static_cast<long long>(r.counters.invalid_detections));
  std::printf("%-28s %12lld\n", "scans without VO pose", static_cast<long long>(r.odometry.no_pose));
  std::printf("%-28s %12lld\n", "VO gaps (prev_utime)", static_cast<long long>(r.odometry.gaps));
  JsonObject j;
  j.Add("eval", "landmarks")
      .Add("log", o.eval.log_path)
      .Add("scans", static_cast<long long>(r.scans))
      .Add("features", static_cast<long long>(features.size()))
      .Add("extra_motion_sigma_rel", params.tracker.extra_motion_sigma_rel)
      .Add("mean_confirmed", r.mean_confirmed)
      .Add("precision", r.precision)
      .Add("recall", r.recall)
      .Add("detection_range_m", r.detection_range_m)
      .Add("rmse_m", r.rmse_m)
      .Add("mean_nees", r.mean_nees)
      .Add("frac_nees_99", r.frac_nees_99)
      .Add("distinct_true", r.distinct_true)
      .Add("distinct_false", r.distinct_false)
      .Add("step_p50_us", r.step_p50_us)
      .Add("step_p99_us", r.step_p99_us)
      .Add("step_max_us", r.step_max_us);
  PrintResult(j);
  return 0;
}

}  // namespace

void RegisterLandmarksCli(cli::Cli& cli) {
  landmarks::RegisterLandmarksModule();

  CLI::App* lm = cli.root->add_subcommand("landmarks", "Landmark tracker tools");
  lm->require_subcommand(1);
  auto eo = std::make_shared<EvalCliOptions>();
  CLI::App* ev = lm->add_subcommand(
      "eval",
      "Replay VO_DELTA + LANDMARK_OBS of a log through the tracker and score the confirmed tracks against "
      "GROUND_TRUTH and the true landmark positions.\n"
      "Example: maploc landmarks eval --log /tmp/s00.lcmlog --osm ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_00.osm "
      "--detection-prob 0.8");
  ev->add_option("--log", eo->eval.log_path, "LCM log with VO_DELTA, LANDMARK_OBS, GROUND_TRUTH")->required();
  ev->add_option("--features", eo->features_csv,
                 "true landmarks, CSV with header x_m,y_m[,class_id] (map frame); with --osm: a map feature CSV\n"
                 "(lat_deg,lon_deg or x_m,y_m, e.g. data/sim_features/07.csv) projected like `maploc scenario`");
  ev->add_option("--osm", eo->osm_path,
                 "the OSM extract the scenario was generated from (its point features, or the projection of --features)");
  ev->add_option("--config", eo->config_path, "YAML with the landmarks node's keys (tracker:, odometry:, ...)");
  ev->add_option("--detection-prob", eo->detection_prob, "overrides tracker.detection_prob");
  ev->add_option("--clutter-density", eo->clutter_density, "overrides tracker.clutter_density [1/m^2]");
  ev->add_option("--max-range", eo->max_range_m, "overrides tracker.max_range_m [m]");
  ev->add_option("--extra-motion-sigma", eo->extra_motion_sigma_rel,
                 "overrides tracker.extra_motion_sigma_rel [m/m] (unmodelled VO scale error)");
  ev->add_option("--detection-range", eo->eval.detection_range_m,
                 "detector range for the recall [m] (default: the log's CONFIG lm_range_m, else --max-range)");
  ev->add_option("--match-radius", eo->eval.match_radius_m, "track-to-feature match radius [m]")
      ->capture_default_str();
  ev->callback([eo, &cli]() { cli.exit_code = RunEval(*eo); });

  auto opt = std::make_shared<landmarks::BenchOptions>();
  CLI::App* b = cli.bench->add_subcommand(
      "landmarks",
      "Landmark tracker step time on simulated scans (optimal vs greedy association), with tracking "
      "quality against the simulated truth.\n"
      "Example: taskset -c 1 maploc bench landmarks --scans 2000 --repeats 5 --landmarks-in-view 50 --detections 30");
  b->add_option("--scans", opt->scans, "scans per repeat")->capture_default_str();
  b->add_option("--repeats", opt->repeats, "repeats; step times are medians over them")->capture_default_str();
  b->add_option("--landmarks-in-view", opt->landmarks_in_view, "mean landmarks inside the 30 m view")
      ->capture_default_str();
  b->add_option("--detections", opt->detections, "mean detections per scan, clutter included")
      ->capture_default_str();
  b->add_option("--clutter", opt->clutter, "mean clutter detections per scan (Poisson)")->capture_default_str();
  b->add_option("--seed", opt->seed, "simulator seed")->capture_default_str();
  b->add_option("--pin-cpu", opt->pin_cpu, "pin to this CPU (like taskset -c N); -1 = no pinning")
      ->capture_default_str();
  b->callback([opt, &cli]() { cli.exit_code = landmarks::RunLandmarksBench(*opt); });
}

}  // namespace maploc
