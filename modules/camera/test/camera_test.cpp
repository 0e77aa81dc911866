#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "camera_node.hpp"
#include "maploc/camera/stereo_source.hpp"
#include "maploc/common/error.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/stereo_frame_t.hpp"
#include "maploc/common/build_paths.hpp"

namespace fs = std::filesystem;
using namespace maploc;

namespace {
const std::string kData = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06";

/// A copy of the first `n` frames of the bundled sequence in a temp folder.
std::string CopySequence(const std::string& name, int n) {
  const fs::path dir = fs::path(MAPLOC_BINARY_DIR) / "tests" / name;
  fs::remove_all(dir);
  fs::create_directories(dir / "image_0");
  fs::create_directories(dir / "image_1");
  fs::copy_file(kData + "/calib.txt", dir / "calib.txt");
  std::ifstream times(kData + "/times.txt");
  std::ofstream out(dir / "times.txt");
  std::string line;
  for (int i = 0; i < n && std::getline(times, line); ++i) out << line << "\n";
  for (int i = 0; i < n; ++i) {
    char f[16];
    std::snprintf(f, sizeof(f), "%06d.png", i);
    fs::copy_file(kData + "/image_0/" + f, dir / "image_0" / f);
    fs::copy_file(kData + "/image_1/" + f, dir / "image_1" / f);
  }
  return dir.string();
}
}  // namespace

TEST_CASE("bundled sequence images are all 1226x370", "[camera]") {
  const auto seq = kitti::OpenSequence(kData);
  const auto size = camera::CheckSequenceImages(seq);
  CHECK(size.width == 1226);  // KITTI 06 rectified size (data/kitti_06/README.md)
  CHECK(size.height == 370);
}

TEST_CASE("an image of the wrong size is rejected naming the file", "[camera]") {
  const std::string dir = CopySequence("cam_wrong_size", 3);
  cv::imwrite(dir + "/image_1/000002.png", cv::Mat(50, 100, CV_8UC1, cv::Scalar(7)));
  const auto seq = kitti::OpenSequence(dir);
  CHECK_THROWS_WITH(camera::CheckSequenceImages(seq),
                    Catch::Contains("image_1/000002.png: image is 100x50, expected 1226x370"));
}

TEST_CASE("a folder without calib.txt is rejected naming the file", "[camera]") {
  const std::string dir = CopySequence("cam_no_calib", 2);
  fs::remove(fs::path(dir) / "calib.txt");
  camera::RegisterCameraModule();
  CHECK_THROWS_WITH(runtime::Runtime(runtime::ConfigNode::FromString(
                                         "modules:\n  camera: {kitti: '" + dir + "'}\n", "t.yaml"),
                                     false),
                    Catch::Contains("calib.txt"));
}

TEST_CASE("camera config needs exactly one source", "[camera]") {
  camera::RegisterCameraModule();
  CHECK_THROWS_WITH(runtime::Runtime(runtime::ConfigNode::FromString("modules:\n  camera: {}\n", "t.yaml"), false),
                    Catch::Contains("t.yaml: modules.camera.kitti: set exactly one of"));
}

TEST_CASE("camera publishes the dataset frames at 10 Hz in lockstep", "[camera]") {
  camera::RegisterCameraModule();
  const std::string rec = std::string(MAPLOC_BINARY_DIR) + "/tests/camera_lockstep.lcm";
  runtime::Runtime rt(runtime::ConfigNode::FromString("modules:\n  camera: {kitti: '" + kData + "', max_frames: 5}\n",
                                                      "t.yaml"),
                      false);
  runtime::RunOptions opt;
  opt.mode = runtime::RunOptions::Mode::kLockstep;
  opt.record_path = rec;
  opt.progress = false;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  runtime::LogReader r(rec);
  runtime::LogEvent ev;
  std::vector<int64_t> utimes;
  int gt = 0;
  while (r.Next(&ev)) {
    if (ev.channel == "GROUND_TRUTH") {
      ground_truth_t g;
      REQUIRE(g.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
      CHECK(g.frame_index == gt);
      ++gt;
    }
    if (ev.channel != "CAMERA_STEREO") continue;
    stereo_frame_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    const int i = static_cast<int>(utimes.size());
    CHECK(m.seq == i);
    CHECK(m.frame_index == i);
    char f[16];
    std::snprintf(f, sizeof(f), "%06d.png", i);
    const cv::Mat ref = cv::imread(kData + "/image_1/" + f, cv::IMREAD_GRAYSCALE);
    REQUIRE(m.right.width == ref.cols);
    REQUIRE(m.right.height == ref.rows);
    CHECK(std::equal(m.right.data.begin(), m.right.data.end(), ref.data));  // pixels as decoded independently
    utimes.push_back(m.utime);
  }
  REQUIRE(utimes.size() == 5);
  for (size_t i = 1; i < utimes.size(); ++i) CHECK(utimes[i] - utimes[i - 1] == 100000);  // 10 Hz on the log clock
  CHECK(gt == 5);
}
