// `maploc scenario`, `maploc eval`, `maploc bench mcl`, `maploc bench mcl-init`.
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/map/map.hpp"
#include "maploc/runtime/cli.hpp"
#include "mcl_tools.hpp"
#include "maploc/sim/scenario.hpp"
#include "maploc/sim/sim_features.hpp"
#ifdef MAPLOC_HAVE_PATHMAP
#include "pathmap_cli.hpp"
#include "maploc/common/build_paths.hpp"
#endif

namespace maploc {
namespace mcl {

void AddScenarioOptions(CLI::App* cmd, ScenarioParams* p, std::string* vo) {
  cmd->add_option("--vo", *vo, "stereo | mono (mono: unknown global scale)")->check(CLI::IsMember({"stereo", "mono"}));
  cmd->add_option("--odometry", p->odometry_path, "Real odometry (KITTI pose file, one pose per frame) instead of the error model");
  cmd->add_option("--odometry-frame-offset", p->odometry_frame_offset,
                  "Pose i of the --odometry file is the pose of frame i + N (a tracker that started late) [frames]")
      ->check(CLI::Range(-100, 100));
  cmd->add_option("--trans-pct", p->trans_pct, "VO translation error target [%]");
  cmd->add_option("--rot-deg-per-m", p->rot_deg_per_m, "VO rotation error target [deg/m]");
  cmd->add_option("--pr-rate", p->pr_rate_hz, "Place matches per second [Hz]");
  cmd->add_option("--pr-alias", p->pr_alias, "Probability of an aliased place match [0, 1]");
  cmd->add_option("--pr-alias-burst-s", p->pr_alias_burst_s,
                  "Aliasing in bursts of this length [s]: the same wrong look-alike place (heading within 30 deg)\n"
                  "for the whole burst, bursts started so that --pr-alias stays the aliased fraction (0 = independent)");
  cmd->add_option("--pr-db-spacing", p->pr_db_spacing_m, "Place database: node spacing along the drive [m]");
  cmd->add_option("--pr-db-noise", p->pr_db_noise_m, "Place database: DGPS error of the nodes, per axis [m]");
  cmd->add_option("--lm-range", p->lm_range_m, "Landmark detection range [m]");
  cmd->add_option("--lm-miss", p->lm_miss, "Landmark miss probability [0, 1]");
  cmd->add_option("--lm-clutter", p->lm_clutter, "Clutter detections per scan (Poisson mean)");
  cmd->add_option("--features", p->features_csv,
                  "Feature CSV (simulated, see scenario-features, or surveyed): LANDMARK_OBS come from it instead of\n"
                  "the OSM point features, and eval's pathmap filter uses it as its map features")
      ->check(CLI::ExistingFile);
  cmd->add_option("--feature-map-error", p->feature_map_error_scale,
                  "--features: the world's landmarks deviate from the CSV by N(0, (k sigma)^2) of each feature's\n"
                  "declared covariance, drawn once per feature (0 = the CSV is exact)");
  cmd->add_option("--gnss-rate", p->gnss_rate_hz, "GNSS fixes per second on channel GNSS (0 = none)");
  cmd->add_option("--gnss-sigma", p->gnss_sigma_m, "GNSS noise per axis, also the sigma the fix reports [m]");
  cmd->add_option("--gnss-bias", p->gnss_bias_m, "Constant GNSS bias [m], direction drawn once per drive, not reported");
  cmd->add_option("--gnss-outage", p->gnss_outages,
                  "No GNSS from START for LEN seconds (START,LEN; repeatable), times from the drive's start")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd->add_option("--map-error-seed", p->map_error_seed,
                  "--features: seed of the world's map-error draw (0 = from --seed); drives through one world share it");
  cmd->add_option("--kidnap-at", p->kidnap_at_s, "Ground truth jumps --kidnap-m at this time [s] (< 0: off)");
  cmd->add_option("--kidnap-m", p->kidnap_m, "Kidnapping distance [m]");
  cmd->add_option("--max-frames", p->max_frames, "Use only the first N frames (0 = all)");
  cmd->add_option("--seed", p->seed, "Random seed");
}

void RegisterScenario(cli::Cli& cli) {
  auto* cmd = cli.root->add_subcommand(
      "scenario",
      "Generate an LCM log of simulated sensor messages from a real KITTI drive (GT poses, RTK GPS,\n"
      "OSM): VO_DELTA (error model or a real trajectory), PLACE_MATCH, LANDMARK_OBS, GROUND_TRUTH.\n"
      "Example: maploc scenario --seq 00 --out /tmp/s00.lcmlog\n"
      "Example: maploc scenario --seq 00 --odometry ../shared/data/kitti_odometry_ground_truth/"
      "reference_results/KITTI_00_SPTAM.txt --out /tmp/s00_sptam.lcmlog");
  auto p = std::make_shared<ScenarioParams>();
  auto data = std::make_shared<std::string>(DefaultDataDir(MAPLOC_SOURCE_DIR));
  auto seq = std::make_shared<std::string>("00");
  auto out = std::make_shared<std::string>();
  auto vo = std::make_shared<std::string>("stereo");
  cmd->add_option("--data", *data, "Data folder with the layout of ../shared/data");
  cmd->add_option("--seq", *seq, "KITTI odometry sequence (00, 05, 07, 09, ...)");
  cmd->add_option("--out", *out, "Output LCM log")->required();
  AddScenarioOptions(cmd, p.get(), vo.get());
  cmd->callback([&cli, p, data, seq, out, vo] {
    p->mono = *vo == "mono";
    const DrivePaths paths = DrivePathsFor(*data, *seq);
    auto m = LoadMapCached(paths.osm);
    const Drive drive = LoadDrive(*data, *seq, *m);
    const ScenarioSummary s = GenerateScenario(drive, *m, *p, *out);
    fmt::print("scenario {} ({} VO) -> {}\n", *seq, *vo, *out);
    fmt::print("  frames {:6d}   length {:8.1f} m   GT->GPS fit rms {:.2f} m (max {:.2f} m; rigid fit rms {:.2f} m)\n",
               s.frames, s.length_m, drive.align_rms_m, drive.align_max_m, drive.align_rigid_rms_m);
    fmt::print("  GPS lever arm from camera 0: {:.2f} m forward, {:.2f} m left\n", drive.gps_lever_arm.x(),
               drive.gps_lever_arm.y());
    fmt::print("  VO_DELTA {:6d}   PLACE_MATCH {:4d} ({} aliased)   LANDMARK_OBS {:6d} ({} detections)\n",
               s.vo_msgs, s.place_msgs, s.place_aliased, s.landmark_msgs, s.landmark_dets);
    if (!p->features_csv.empty())
      fmt::print("  LANDMARK_OBS from {} ({}), not from the OSM point features\n", p->features_csv,
                 FeatureCsvIsSimulated(p->features_csv) ? "SIMULATED features" : "surveyed features");
    if (s.gnss_msgs > 0)
      fmt::print("  GNSS {:6d} fixes (sigma {:.1f} m, bias {:.1f} m)\n", s.gnss_msgs, p->gnss_sigma_m, p->gnss_bias_m);
    if (s.kidnap_frame >= 0) fmt::print("  kidnapping at step {} (jump {:.1f} m)\n", s.kidnap_frame, s.kidnap_jump_m);
    else fmt::print("  VO KITTI metric: t_rel {:.2f} %   r_rel {:.4f} deg/m\n", s.vo_t_rel_pct, s.vo_r_rel_deg_per_m);
    cli.exit_code = 0;
  });
}

// "a..b" or "a" -> [a, b] (throws maploc::Error).
void ParseRange(const std::string& s, double* a, double* b) {
  const auto dots = s.find("..");
  try {
    size_t pos = 0;
    if (dots == std::string::npos) {
      *a = *b = std::stod(s, &pos);
      if (pos == s.size()) return;
    } else {
      const std::string sa = s.substr(0, dots), sb = s.substr(dots + 2);
      size_t pb = 0;
      *a = std::stod(sa, &pos);
      *b = std::stod(sb, &pb);
      if (pos == sa.size() && pb == sb.size()) return;
    }
  } catch (const std::exception&) {
  }
  throw Error("--offset-m '" + s + "': expected MIN..MAX in metres (e.g. 1..4)");
}

void RegisterScenarioFeatures(cli::Cli& cli) {
  auto* cmd = cli.root->add_subcommand(
      "scenario-features",
      "Write SIMULATED roadside trees/poles along the OSM roads a KITTI drive uses (both sides, random\n"
      "spacing, offset beyond the kerb, dimensions) as a feature CSV for `scenario/eval --features`.\n"
      "The CSV is flagged simulated (comment line with the parameters and seed); it is not real data.\n"
      "Example: maploc scenario-features --seq 07 --out data/sim_features/07.csv --seed 1");
  auto p = std::make_shared<SimFeatureParams>();
  auto data = std::make_shared<std::string>(DefaultDataDir(MAPLOC_SOURCE_DIR));
  auto seq = std::make_shared<std::string>("00");
  auto out = std::make_shared<std::string>();
  auto offset = std::make_shared<std::string>("1..4");
  auto range = std::make_shared<double>(30.0);
  cmd->add_option("--data", *data, "Data folder with the layout of ../shared/data");
  cmd->add_option("--seq", *seq, "KITTI odometry sequence (00, 05, 07, 09, ...)");
  cmd->add_option("--out", *out, "Output feature CSV")->required();
  cmd->add_option("--spacing-m", p->spacing_m, "Mean spacing along the road, per side [m]");
  cmd->add_option("--spacing-jitter", p->spacing_jitter, "Gaps uniform in (1 +- jitter) * spacing [0, 1)");
  cmd->add_option("--offset-m", *offset, "Lateral offset beyond the kerb MIN..MAX [m]");
  cmd->add_option("--sigma-m", p->sigma_m, "Declared map position std of the features [m]");
  cmd->add_option("--tree-fraction", p->tree_fraction, "Probability of a tree (else a pole) [0, 1]");
  cmd->add_option("--clear-of-drive-m", p->clear_of_drive_m, "Minimum distance to the driven trajectory [m]");
  cmd->add_option("--lm-range", *range, "Range for the 'frames with a feature in range' statistic [m]");
  cmd->add_option("--seed", p->seed, "Random seed");
  cmd->callback([&cli, p, data, seq, out, offset, range] {
    ParseRange(*offset, &p->offset_min_m, &p->offset_max_m);
    std::string err;
    if (!p->Validate(&err)) throw Error(err);
    const DrivePaths paths = DrivePathsFor(*data, *seq);
    auto m = LoadMapCached(paths.osm);
    const Drive drive = LoadDrive(*data, *seq, *m);
    std::vector<Eigen::Vector3d> xyh;
    for (const SE2& T : drive.T_map_body) xyh.emplace_back(T.x, T.y, T.theta);
    SimFeatureStats st;
    const std::vector<SimFeature> f = GenerateRoadsideFeatures(m->roads(), xyh, *p, &st);
    if (std::filesystem::path(*out).has_parent_path())
      std::filesystem::create_directories(std::filesystem::path(*out).parent_path());
    WriteSimFeatureCsv(*out, f, m->projection(), *p,
                       fmt::format("KITTI {} roads of {}", *seq, std::filesystem::path(paths.osm).filename().string()));
    std::vector<map::MapFeature> mf;
    for (const auto& x : f) { map::MapFeature a; a.p_map = x.p_map; mf.push_back(a); }
    const map::FeatureIndex idx(mf);
    int in_range = 0;
    for (const SE2& T : drive.T_map_body) in_range += !idx.WithinRadius(T.translation(), *range).empty();
    const double frac = drive.T_map_body.empty() ? 0.0 : static_cast<double>(in_range) / drive.T_map_body.size();
    fmt::print("scenario-features {} -> {} (SIMULATED)\n", *seq, *out);
    fmt::print("  used road segments {}  ({:.0f} m)   candidates {}   dropped: other road {}, near drive {}\n",
               st.used_segments, st.used_length_m, st.candidates, st.dropped_other_road, st.dropped_near_drive);
    fmt::print("  features {}  ({:.1f} per km of used road)   frames with one within {:.0f} m: {:.1f} %\n", f.size(),
               st.used_length_m > 0 ? 1000.0 * f.size() / st.used_length_m : 0.0, *range, 100.0 * frac);
    JsonObject j;
    j.Add("seq", *seq).Add("features", static_cast<long long>(f.size())).Add("used_segments", st.used_segments);
    j.Add("used_length_m", st.used_length_m).Add("frames_in_range_frac", frac).AddBool("simulated", true);
    j.Add("seed", static_cast<long long>(p->seed));
    PrintResult(j);
    cli.exit_code = 0;
  });
}

}  // namespace mcl

void RegisterMclCli(cli::Cli& cli) {
  mcl::RegisterMclModule();
  mcl::RegisterScenario(cli);
  mcl::RegisterScenarioFeatures(cli);
  mcl::RegisterEvalCli(cli);
  mcl::RegisterBenchCli(cli);
#ifdef MAPLOC_HAVE_PATHMAP
  pathmap::RegisterPathMapCli(cli);  // maploc bench pathmap
#endif
}

}  // namespace maploc
