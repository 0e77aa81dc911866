#include <memory>

#include "maploc/runtime/cli.hpp"
#include "vo_bench.hpp"
#include "vo_node.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/common/data_dir.hpp"

namespace maploc {

void RegisterVoCli(cli::Cli& cli) {
  vo::RegisterVoNode();
  auto o = std::make_shared<vo::BenchOptions>();
  o->kitti_dir = DefaultDataDir(MAPLOC_SOURCE_DIR, "kitti_odometry_seq06_stereo_000000-000050");
  CLI::App* b = cli.bench->add_subcommand(
      "vo",
      "Stereo (or --mono) visual odometry on a KITTI odometry folder: per-frame time, drift, KITTI metrics.\n"
      "Example: taskset -c 1 maploc bench vo --kitti ../shared/data/kitti_odometry_seq06_stereo_000000-000050 "
      "--out /tmp/vo.txt --plot /tmp/vo.png");
  b->add_option("--kitti", o->kitti_dir, "KITTI odometry folder (image_0, image_1, calib.txt, times.txt[, poses.txt])")
      ->capture_default_str();
  b->add_option("--camera", o->camera_yaml, "YAML camera model (fx, fy, cx, cy, baseline_m) instead of calib.txt");
  b->add_flag("--mono", o->mono, "monocular VO on the left images (reports rotation, direction and scale drift)");
  b->add_option("--frames", o->frames, "process the first N frames (0 = all)")->check(cli::NonNegative());
  b->add_option("--repeat", o->repeats, "timing repeats of the whole run")->check(cli::Positive())->capture_default_str();
  b->add_option("--upscale", o->upscale, "resize frames to WxH before VO (e.g. 1280x1024; intrinsics are scaled)");
  b->add_option("--out", o->out, "write the trajectory in KITTI format here and in TUM format next to it (.tum.txt)");
  b->add_option("--plot", o->plot, "write a PNG of the trajectory against ground truth");
  b->add_option("--set", o->set, "override a VO parameter, e.g. --set klt_window=11 (repeatable)");
  b->add_option("--camera-height", o->camera_height_m, "mono: camera height above the road for the ground-plane scale [m]")
      ->capture_default_str();
  b->add_option("--anchor-viso2", o->anchor_viso2,
                 "run this LIBVISO2 runner (bash ../shared/anchors/libviso2/build.sh OUT; OUT/viso2_runner) on the "
                 "same frames after ours and add its median time, drift and the ratios to RESULT");
  b->callback([o, &cli] { cli.exit_code = o->mono ? vo::RunMonoBench(*o) : vo::RunVoBench(*o); });
}

}  // namespace maploc
