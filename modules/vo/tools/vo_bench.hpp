#pragma once
// `maploc bench vo`: runs the stereo (or monocular) VO over a KITTI odometry folder.
#include <string>
#include <vector>

namespace maploc::vo {

struct BenchOptions {
  std::string kitti_dir;
  std::string camera_yaml;    // optional camera model overriding calib.txt
  bool mono = false;
  int frames = 0;             // 0 = all
  int repeats = 3;            // timing repeats over the whole run
  std::string upscale;        // "WxH" or empty
  std::string out;            // KITTI trajectory; TUM next to it (.tum.txt)
  std::string plot;           // PNG
  std::vector<std::string> set;  // key=value overrides of StereoParams
  double camera_height_m = 1.65;  // mono ground-plane scale (KITTI cam0 height [R])
  std::string anchor_viso2;       // LIBVISO2 runner (built out of tree) to run on the same frames
};

int RunVoBench(const BenchOptions& o);
int RunMonoBench(const BenchOptions& o);

}  // namespace maploc::vo
