// The N-camera rig: folder reader, the KITTI stand-in and the pano_camera source.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "camera_node.hpp"
#include "maploc/camera/rig.hpp"
#include "maploc/camera/rig_standin.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/gnss_fix_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/runtime.hpp"

namespace fs = std::filesystem;
using namespace maploc;

namespace {
const std::string kKitti = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06";
const std::string kRig = std::string(MAPLOC_SOURCE_DIR) + "/data/rig_06";

std::string StandIn(const std::string& name, bool right, int frames) {
  camera::StandInOptions o;
  o.kitti_dir = kKitti;
  o.out_dir = (fs::path(MAPLOC_BINARY_DIR) / "tests" / name).string();
  fs::remove_all(o.out_dir);
  o.right_eye = right;
  o.size = {128, 96};
  o.max_frames = frames;
  REQUIRE(camera::WriteKittiStandInRig(o) == static_cast<size_t>(frames));
  return o.out_dir;
}

void Replace(const std::string& path, const std::string& from, const std::string& to) {
  std::ifstream in(path);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  s.replace(at, from.size(), to);
  std::ofstream(path) << s;
}
}  // namespace

TEST_CASE("stand-in crops are 4:3, inside the image and span it evenly", "[camera][rig]") {
  const camera::ImageSize src{1226, 370};
  const auto crops = camera::StandInCrops(src, {1024, 768}, 6);
  REQUIRE(crops.size() == 6);
  CHECK(crops.front().x0 == 0);
  CHECK(crops.back().x0 + crops.back().width == src.width);
  for (size_t c = 0; c < crops.size(); ++c) {
    CHECK(crops[c].height == src.height);
    CHECK(std::abs(crops[c].width * 3.0 / crops[c].height - 4.0) < 3.0 / crops[c].height + 1e-12);  // rounding: 1 px
    CHECK(crops[c].x0 >= 0);
    if (c > 0) CHECK(std::abs((crops[c].x0 - crops[c - 1].x0) - (src.width - crops[c].width) / 5.0) <= 1.0);
  }
  CHECK_THROWS_WITH(camera::StandInCrops(src, {0, 768}, 6), Catch::Contains("size must be positive"));
}

TEST_CASE("the bundled rig is the stand-in generator's output of the bundled frames", "[camera][rig]") {
  const camera::Rig bundled = camera::OpenRig(kRig);
  REQUIRE(bundled.cameras.size() == 6);
  REQUIRE(bundled.size() == 40);
  const std::string fresh_dir = StandIn("rig_fresh", false, 40);
  const camera::Rig fresh = camera::OpenRig(fresh_dir);
  for (size_t c = 0; c < 6; ++c) {
    CHECK(bundled.cameras[c].fx == Approx(fresh.cameras[c].fx).epsilon(1e-12));
    CHECK(bundled.cameras[c].cx == Approx(fresh.cameras[c].cx).epsilon(1e-12));
    for (size_t i : {size_t{0}, size_t{39}}) {
      const cv::Mat a = cv::imread(bundled.images[c][i], cv::IMREAD_GRAYSCALE);
      const cv::Mat b = cv::imread(fresh.images[c][i], cv::IMREAD_GRAYSCALE);
      REQUIRE(a.size() == b.size());
      CHECK(cv::countNonZero(a != b) == 0);
    }
  }
  CHECK(bundled.gps.size() == 40);
  REQUIRE(bundled.poses.size() == 40);
}

TEST_CASE("stand-in intrinsics map a crop pixel to the KITTI pixel it was cut from", "[camera][rig]") {
  const auto seq = kitti::OpenSequence(kKitti);
  const camera::Rig rig = camera::OpenRig(StandIn("rig_intr", false, 1));
  const auto crops = camera::StandInCrops({1226, 370}, {128, 96}, 6);
  // A ray through KITTI pixel (u, v) = (fx X/Z + cx, fy Y/Z + cy) lands in camera c at
  // (fx_c X/Z + cx_c, ...); with the crop's resampling (pixel centres) that is (u - x0 + 0.5) s - 0.5.
  for (size_t c = 0; c < 6; ++c) {
    const auto& k = rig.cameras[c];
    const double s = 128.0 / crops[c].width;
    for (double x_over_z : {-0.3, 0.0, 0.4}) {
      const double u = seq.calib.fx * x_over_z + seq.calib.cx;
      CHECK(k.fx * x_over_z + k.cx == Approx((u - crops[c].x0 + 0.5) * s - 0.5).margin(1e-9));
    }
  }
}

TEST_CASE("the right-eye stand-in's poses are the left eye's moved by the stereo baseline", "[camera][rig]") {
  const auto seq = kitti::OpenSequence(kKitti);
  const camera::Rig l = camera::OpenRig(StandIn("rig_eye_l", false, 5));
  const camera::Rig r = camera::OpenRig(StandIn("rig_eye_r", true, 5));
  for (size_t i = 0; i < 5; ++i) {
    const Eigen::Vector3d d = r.poses[i].col(3) - l.poses[i].col(3);
    CHECK(d.norm() == Approx(seq.calib.baseline_m).epsilon(1e-6));  // poses.txt keeps 10 digits
    CHECK(d.dot(l.poses[i].col(0)) == Approx(seq.calib.baseline_m).epsilon(1e-6));  // along the camera's x (right)
  }
}

TEST_CASE("a broken rig folder is rejected naming the file and the field", "[camera][rig]") {
  const std::string dir = StandIn("rig_broken", false, 3);
  Replace(dir + "/rig.txt", "cam2 128 96", "cam2 128 9x6");
  CHECK_THROWS_WITH(camera::OpenRig(dir), Catch::Contains("rig.txt:4: field 'height' = '9x6' is not a finite number"));
  Replace(dir + "/rig.txt", "cam2 128 9x6", "cam2 128 96");
  cv::imwrite(dir + "/cam3/000001.png", cv::Mat(10, 20, CV_8UC1, cv::Scalar(1)));
  CHECK_THROWS_WITH(camera::OpenRig(dir), Catch::Contains("cam3/000001.png: image is 20x10, expected 128x96 (camera cam3"));
  fs::remove(dir + "/cam3/000001.png");
  CHECK_THROWS_WITH(camera::OpenRig(dir), Catch::Contains("cam3: 2 images, expected 3"));
  fs::remove_all(dir + "/cam3");
  CHECK_THROWS_WITH(camera::OpenRig(dir), Catch::Contains("cam3: camera folder not found"));
  CHECK_THROWS_WITH(camera::OpenRig(dir + "/nope"), Catch::Contains("nope: rig folder not found"));
}

TEST_CASE("pano_camera publishes every camera, masks applied, at its rate with GT and GNSS", "[camera][rig]") {
  const std::string dir = StandIn("rig_pano", false, 12);
  fs::create_directories(dir + "/masks");
  cv::Mat mask(96, 128, CV_8UC1, cv::Scalar(255));
  mask.rowRange(72, 96).setTo(0);  // the bottom quarter: a vehicle body in view
  cv::imwrite(dir + "/masks/cam4.png", mask);
  camera::RegisterPanoCameraModule();
  const std::string rec = std::string(MAPLOC_BINARY_DIR) + "/tests/rig_pano.lcm";
  runtime::Runtime rt(runtime::ConfigNode::FromString(
                          "modules:\n  pano: {type: pano_camera, rig: '" + dir + "', frame_step: 5}\n", "t.yaml"),
                      false);
  runtime::RunOptions opt;
  opt.mode = runtime::RunOptions::Mode::kLockstep;
  opt.record_path = rec;
  opt.progress = false;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  const camera::Rig rig = camera::OpenRig(dir);
  std::vector<int64_t> utimes;
  int gt = 0, gnss = 0;
  runtime::LogEvent ev;
  for (runtime::LogReader r(rec); r.Next(&ev);) {
    const int n = static_cast<int>(ev.data.size());
    if (ev.channel == "GROUND_TRUTH") ++gt;
    if (ev.channel == "GNSS") {
      gnss_fix_t f;
      REQUIRE(f.decode(ev.data.data(), 0, n) > 0);
      CHECK(f.latitude_deg == Approx(rig.gps[static_cast<size_t>(5 * gnss)].lat_deg).epsilon(1e-12));
      ++gnss;
    }
    if (ev.channel != "CAMERA_PANO") continue;
    pano_frame_t m;
    REQUIRE(m.decode(ev.data.data(), 0, n) > 0);
    const size_t i = 5 * utimes.size();  // frame_step 5: frames 0, 5, 10
    CHECK(m.frame_index == static_cast<int>(i));
    REQUIRE(m.num_cameras == 6);
    for (size_t c = 0; c < 6; ++c) {
      cv::Mat ref = cv::imread(rig.images[c][i], cv::IMREAD_GRAYSCALE);
      if (c == 4) ref.setTo(0, mask == 0);
      REQUIRE(m.cameras[c].width == 128);
      REQUIRE(m.cameras[c].data.size() == ref.total());
      CHECK(std::equal(m.cameras[c].data.begin(), m.cameras[c].data.end(), ref.data));
    }
    utimes.push_back(m.utime);
  }
  REQUIRE(utimes.size() == 3);
  for (size_t i = 1; i < utimes.size(); ++i) CHECK(utimes[i] - utimes[i - 1] == 500000);  // 2 Hz default rate
  CHECK(gt == 3);
  CHECK(gnss == 3);
}

TEST_CASE("pano_camera config needs exactly one source", "[camera][rig]") {
  camera::RegisterPanoCameraModule();
  CHECK_THROWS_WITH(
      runtime::Runtime(runtime::ConfigNode::FromString("modules:\n  pano: {type: pano_camera}\n", "t.yaml"), false),
      Catch::Contains("t.yaml: modules.pano.rig: set exactly one of"));
}
