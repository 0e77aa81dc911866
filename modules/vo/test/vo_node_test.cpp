#include <atomic>
#include <fstream>

#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>

#include "maploc/common/kitti.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/stereo_frame_t.hpp"
#include "maploc/eval/trajectory.hpp"
#include "maploc/vo_delta_t.hpp"
#include "camera_file.hpp"
#include "maploc/runtime/params.hpp"
#include "vo_node.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;

namespace {
void FillImage(const cv::Mat& m, image_t* img) {
  img->width = m.cols;
  img->height = m.rows;
  img->stride = m.cols;
  img->pixel_format = image_t::FORMAT_GRAY8;
  img->size = m.cols * m.rows;
  img->data.assign(m.data, m.data + img->size);
}
}  // namespace

TEST_CASE("vo node turns a replayed KITTI log into VO_DELTA and survives a broken frame", "[vo][node]") {
  using namespace maploc::runtime;
  vo::RegisterVoNode();
  const std::string dir = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06";
  const auto seq = kitti::OpenSequence(dir);
  const std::string log = std::string(MAPLOC_BINARY_DIR) + "/tests/vo_node_in.lcm";
  const int frames = 8, broken = 5;  // frame 5 arrives with an unknown pixel format
  {
    LogWriter w(log);
    for (int i = 0; i < frames; ++i) {
      stereo_frame_t f{};
      f.utime = 1000000 + i * 100000;
      f.seq = i;
      f.frame_index = i;
      FillImage(cv::imread(seq.left_images[i], cv::IMREAD_GRAYSCALE), &f.left);
      FillImage(cv::imread(seq.right_images[i], cv::IMREAD_GRAYSCALE), &f.right);
      if (i == broken) f.left.pixel_format = 99;
      std::vector<uint8_t> b(static_cast<size_t>(f.getEncodedSize()));
      f.encode(b.data(), 0, static_cast<int>(b.size()));
      w.Write(f.utime, "CAMERA_STEREO", b.data(), b.size());
    }
  }
  Runtime rt(ConfigNode::FromString("modules:\n  vo: {type: vo, calib: '" + dir + "/calib.txt'}\n", "vo_node_test.yaml"), true);
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLockstep;
  opt.replay_log = log;
  opt.record_path = std::string(MAPLOC_BINARY_DIR) + "/tests/vo_node_out.lcm";
  opt.progress = false;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  std::vector<vo_delta_t> out;
  LogEvent ev;
  for (LogReader r(opt.record_path); r.Next(&ev);) {
    if (ev.channel != "VO_DELTA") continue;
    vo_delta_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    out.push_back(m);
  }
  REQUIRE(out.size() == static_cast<size_t>(frames));  // one message per frame, failures included
  REQUIRE(out[0].status == vo_delta_t::STATUS_LOST);   // first frame: nothing to compare with
  REQUIRE(out[broken].status == vo_delta_t::STATUS_LOST);
  // After the broken frame the track restarts against frame 4 (its features are kept), so
  // frame 6 measures two frames of motion and frame 7 is a normal step again.
  for (int i : {1, 2, 3, 4, 6, 7}) {
    INFO("frame " << i);
    REQUIRE(out[i].status != vo_delta_t::STATUS_LOST);
    REQUIRE(out[i].utime == 1000000 + i * 100000);
    REQUIRE(out[i].inliers > 50);
  }
  // Integrated planar odometry vs ground truth over the 7 steps (about 8 m forward): the planar
  // x is the camera z; 2 % is the VISO2-S error class (algorithms.md 2.5) plus the 0.1 m of one
  // frame's noise.
  const auto g = eval::FromKittiPose(seq.poses[0]).inverse() * eval::FromKittiPose(seq.poses[frames - 1]);
  REQUIRE(out.back().odom_x == Approx(g.translation().z()).margin(0.02 * g.translation().z() + 0.1));
  REQUIRE(out.back().odom_distance > 0.9 * g.translation().norm());
  REQUIRE(out[broken].odom_x == Approx(out[broken - 1].odom_x));  // lost: odometry unchanged
}

TEST_CASE("camera model from KITTI calib and YAML, with clear errors", "[vo][config]") {
  using namespace maploc::vo;
  const auto k = CameraModelFromKitti(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/calib.txt");
  REQUIRE(k.baseline_m == Approx(0.537).margin(0.01));
  const std::string path = "/tmp/maploc_vo_test_camera.yaml";
  std::ofstream(path) << "camera:\n  fx: 700\n  fy: 700\n  cx: 640\n  cy: 512\n  baseline_m: 0.3\n  width: 1280\n  height: 1024\n";
  const auto c = CameraModelFromYaml(path);
  REQUIRE(c.fx == 700);
  REQUIRE(c.width == 1280);
  const auto half = c.Resized(640, 512);
  REQUIRE(half.fx == Approx(350));
  REQUIRE(half.cx == Approx(319.75));
  std::ofstream(path) << "fx: 700\nfy: 700\ncx: 640\ncy: 512\nbaseline: 0.3\n";
  REQUIRE_THROWS_WITH(CameraModelFromYaml(path), Catch::Contains("unknown key 'baseline'"));
  std::ofstream(path) << "fx: 700\nfy: 700\ncx: 640\ncy: 512\n";
  REQUIRE_THROWS_WITH(CameraModelFromYaml(path), Catch::Contains("missing key 'baseline_m'"));
  std::ofstream(path) << "fx: abc\nfy: 700\ncx: 640\ncy: 512\nbaseline_m: 0.3\n";
  REQUIRE_THROWS_WITH(CameraModelFromYaml(path), Catch::Contains("fx: expected a number"));
}

TEST_CASE("vo parameters are read strictly from their config section", "[vo][config]") {
  using namespace maploc::runtime;
  const ConfigNode ok = ConfigNode::FromString(
      "calib: c.txt\nstereo:\n  bucket_px: 32\n  reweighting: false\n  seed: 7\n", "vo.yaml");
  vo::VoNodeParams p;
  ReadParams(ok, &p);
  ok.CheckAllUsed();
  CHECK(p.calib == "c.txt");
  CHECK(p.stereo.bucket_px == 32);
  CHECK(!p.stereo.reweighting);
  CHECK(p.stereo.seed == 7u);
  CHECK(p.stereo.klt_window == vo::StereoParams{}.klt_window);
  CHECK(maploc::params::Check(p).empty());
  const ConfigNode typo = ConfigNode::FromString("stereo:\n  bucket_pix: 32\n", "vo.yaml");
  ReadParams(typo, &p);
  REQUIRE_THROWS_WITH(typo.CheckAllUsed(), Catch::Contains("vo.yaml:2") && Catch::Contains("stereo.bucket_px"));
  vo::VoNodeParams q;
  REQUIRE_THROWS_WITH(ReadParams(ConfigNode::FromString("stereo: {klt_levels: 9}\n", "vo.yaml"), &q),
                      Catch::Contains("vo.yaml:1") && Catch::Contains("stereo.klt_levels") && Catch::Contains("[0, 6]"));
  REQUIRE_THROWS_WITH(ReadParams(ConfigNode::FromString("stereo: {fast_threshold: high}\n", "vo.yaml"), &q),
                      Catch::Contains("stereo.fast_threshold") && Catch::Contains("expected an integer"));
}
