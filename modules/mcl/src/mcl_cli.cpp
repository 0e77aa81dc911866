// `maploc scenario`, `maploc eval`, `maploc bench mcl`, `maploc bench mcl-init` (issue 6).
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/map/map.hpp"
#include "maploc/runtime/cli.hpp"
#include "mcl_tools.hpp"
#include "scenario.hpp"
#ifdef MAPLOC_HAVE_PATHMAP
#include "maploc/mcl/pathmap/pathmap_cli.hpp"
#endif

namespace maploc {
namespace mcl {

std::string DefaultDataDir() {
  namespace fs = std::filesystem;
  for (const std::string& c : {std::string(MAPLOC_SOURCE_DIR) + "/../shared/data",
                               std::string(MAPLOC_SOURCE_DIR) + "/../../shared/data"})
    if (fs::exists(c)) return fs::weakly_canonical(c).string();
  return std::string(MAPLOC_SOURCE_DIR) + "/../shared/data";
}

std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm) {
  if (!std::filesystem::exists(osm)) throw Error(osm + ": OSM extract not found");
  map::MapParams mp;
  return std::make_shared<const map::Map>(
      map::Map::LoadOrCompile(osm, mp, std::string(MAPLOC_BINARY_DIR) + "/map-cache"));
}

void AddScenarioOptions(CLI::App* cmd, ScenarioParams* p, std::string* vo) {
  cmd->add_option("--vo", *vo, "stereo | mono (mono: unknown global scale)")->check(CLI::IsMember({"stereo", "mono"}));
  cmd->add_option("--odometry", p->odometry_path, "Real odometry (KITTI pose file, one pose per frame) instead of the error model");
  cmd->add_option("--trans-pct", p->trans_pct, "VO translation error target [%]");
  cmd->add_option("--rot-deg-per-m", p->rot_deg_per_m, "VO rotation error target [deg/m]");
  cmd->add_option("--pr-rate", p->pr_rate_hz, "Place matches per second [Hz]");
  cmd->add_option("--pr-alias", p->pr_alias, "Probability of an aliased place match [0, 1]");
  cmd->add_option("--lm-range", p->lm_range_m, "Landmark detection range [m]");
  cmd->add_option("--lm-miss", p->lm_miss, "Landmark miss probability [0, 1]");
  cmd->add_option("--lm-clutter", p->lm_clutter, "Clutter detections per scan (Poisson mean)");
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
  auto data = std::make_shared<std::string>(DefaultDataDir());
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
    fmt::print("  frames {:6d}   length {:8.1f} m   GT->GPS fit rms {:.2f} m (max {:.2f} m)\n", s.frames,
               s.length_m, drive.align_rms_m, drive.align_max_m);
    fmt::print("  VO_DELTA {:6d}   PLACE_MATCH {:4d} ({} aliased)   LANDMARK_OBS {:6d} ({} detections)\n",
               s.vo_msgs, s.place_msgs, s.place_aliased, s.landmark_msgs, s.landmark_dets);
    if (s.kidnap_frame >= 0) fmt::print("  kidnapping at step {} (jump {:.1f} m)\n", s.kidnap_frame, s.kidnap_jump_m);
    else fmt::print("  VO KITTI metric: t_rel {:.2f} %   r_rel {:.4f} deg/m\n", s.vo_t_rel_pct, s.vo_r_rel_deg_per_m);
    cli.exit_code = 0;
  });
}

}  // namespace mcl

void RegisterMclCli(cli::Cli& cli) {
  mcl::RegisterMclModule();
  mcl::RegisterScenario(cli);
  mcl::RegisterEvalCli(cli);
  mcl::RegisterBenchCli(cli);
#ifdef MAPLOC_HAVE_PATHMAP
  pathmap::RegisterPathMapCli(cli);  // maploc bench pathmap
#endif
}

}  // namespace maploc
