// `maploc rig standin|info`: the six-camera stand-in rig cut from KITTI frames, and a rig folder's
// summary.
#include <cstdio>
#include <memory>

#include "maploc/camera/rig.hpp"
#include "maploc/camera/rig_standin.hpp"
#include "maploc/common/error.hpp"
#include "maploc/runtime/cli.hpp"

namespace maploc::camera {

void RegisterRigCli(cli::Cli& cli) {
  CLI::App* top = cli.root->add_subcommand(
      "rig", "N-camera rig folders (panoramic head): the KITTI stand-in, info.\nExample: maploc rig info data/rig_06");
  top->require_subcommand(1);

  struct Opts {
    StandInOptions o;
    std::string eye = "left";
  };
  auto s = std::make_shared<Opts>();
  CLI::App* standin = top->add_subcommand(
      "standin",
      "Write a six-camera stand-in rig from a KITTI odometry folder: camera c = a 4:3 crop of the eye's image, the\n"
      "crops evenly spaced across it, resampled to --width x --height (true pinhole intrinsics in rig.txt).\n"
      "It is a stand-in built from KITTI, not a Ladybug recording: all six cameras face forward.\n"
      "Example (the load size): maploc rig standin --kitti ../shared/data/kitti_odometry_seq06_stereo_000000-000050 \\\n"
      "           --width 1024 --height 768 --out out/rig_06_full");
  standin->add_option("--kitti", s->o.kitti_dir, "KITTI odometry folder (image_0/1, calib.txt, times.txt[, poses.txt, gps.csv])")->required();
  standin->add_option("--out", s->o.out_dir, "rig folder to write")->required();
  standin->add_option("--eye", s->eye, "left (image_0) or right (image_1, 0.54 m to the right)")->capture_default_str();
  standin->add_option("--cameras", s->o.num_cameras, "cameras [-]")->capture_default_str();
  standin->add_option("--width", s->o.size.width, "per-camera width [px]")->capture_default_str();
  standin->add_option("--height", s->o.size.height, "per-camera height [px]")->capture_default_str();
  standin->add_option("--max-frames", s->o.max_frames, "first N frames only (0 = all)")->capture_default_str();
  standin->add_option("--gps", s->o.gps_csv, "per-frame GNSS CSV (default: the KITTI folder's gps.csv when present)");
  standin->callback([s, &cli] {
    if (s->eye != "left" && s->eye != "right") throw Error("--eye must be left or right, got '" + s->eye + "'");
    s->o.right_eye = s->eye == "right";
    const size_t n = WriteKittiStandInRig(s->o);
    std::printf("rig standin: %s (%s eye) -> %s: %zu frames x %d cameras %dx%d\n", s->o.kitti_dir.c_str(),
                s->eye.c_str(), s->o.out_dir.c_str(), n, s->o.num_cameras, s->o.size.width, s->o.size.height);
    cli.exit_code = 0;
  });

  auto dir = std::make_shared<std::string>();
  CLI::App* info = top->add_subcommand("info", "Check a rig folder and print its cameras.\nExample: maploc rig info data/rig_06");
  info->add_option("dir", *dir, "rig folder")->required();
  info->callback([dir, &cli] {
    const Rig rig = OpenRig(*dir);
    std::printf("rig %s: %zu cameras, %zu frames (%.2f s), poses %s, GNSS fixes %zu\n", dir->c_str(), rig.cameras.size(),
                rig.size(), rig.times_s.back() - rig.times_s.front(), rig.poses.empty() ? "no" : "yes", rig.gps.size());
    for (const auto& c : rig.cameras)
      std::printf("  %s: %dx%d fx %.2f fy %.2f cx %.2f cy %.2f t_rig_cam (%.3f, %.3f, %.3f) m%s\n", c.name.c_str(),
                  c.size.width, c.size.height, c.fx, c.fy, c.cx, c.cy, c.T_rig_cam[3], c.T_rig_cam[7], c.T_rig_cam[11],
                  c.mask_path.empty() ? "" : ", masked");
    cli.exit_code = 0;
  });
}

}  // namespace maploc::camera
