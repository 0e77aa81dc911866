// The placerec node in the runtime (lockstep replay): KITTI 06 frames as one-camera pano frames.
#include <catch2/catch.hpp>

#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "maploc/common/kitti.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/placerec/placedb.hpp"
#include "placerec_node.hpp"
#include "maploc/placerec/matcher.hpp"
#include "maploc/placerec/sad_baseline.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::placerec;

TEST_CASE("placerec node matches replayed KITTI frames and skips a malformed frame", "[placerec][node]") {
  const auto seq = kitti::OpenSequence(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06");
  // Database: the even frames; queries: the odd frames (about 0.6 m from a node).
  std::vector<TraversalFrame> even;
  for (size_t i = 0; i < seq.poses.size(); i += 2)
    even.push_back({static_cast<int>(i), seq.poses[i](2, 3), -seq.poses[i](0, 3), 0.0, false});
  PlaceDbBuildParams bp;
  bp.spacing_m = 0.0;
  const auto load = [&](int f) { return std::vector<cv::Mat>{cv::imread(seq.left_images[f], cv::IMREAD_GRAYSCALE)}; };
  const PlaceDatabase db = BuildPlaceDatabase(even, bp, load, nullptr);
  const std::string db_path = std::string(MAPLOC_BINARY_DIR) + "/tests/placerec_node.pdb";
  db.Save(db_path);

  const std::string log = std::string(MAPLOC_BINARY_DIR) + "/tests/placerec_node_in.lcm";
  int written = 0;
  {
    runtime::LogWriter w(log);
    for (size_t i = 1; i < seq.size(); i += 2) {
      const cv::Mat img = cv::imread(seq.left_images[i], cv::IMREAD_GRAYSCALE);
      pano_frame_t f{};
      f.utime = 1000000 + static_cast<int64_t>(i) * 100000;
      f.seq = written;
      f.frame_index = static_cast<int32_t>(i);
      const bool malformed = i == 21;  // two cameras for a one-camera database
      f.num_cameras = malformed ? 2 : 1;
      f.cameras.resize(static_cast<size_t>(f.num_cameras));
      for (auto& c : f.cameras) {
        c.utime = f.utime;
        c.width = img.cols;
        c.height = img.rows;
        c.stride = static_cast<int32_t>(img.step);
        c.pixel_format = image_t::FORMAT_GRAY8;
        c.data.assign(img.data, img.data + img.step * img.rows);
        c.size = static_cast<int32_t>(c.data.size());
      }
      std::vector<uint8_t> b(static_cast<size_t>(f.getEncodedSize()));
      f.encode(b.data(), 0, static_cast<int>(b.size()));
      w.Write(f.utime, "CAMERA_PANO", b.data(), b.size());
      ++written;
    }
  }
  RegisterPlacerecNode();
  runtime::Runtime rt(runtime::ConfigNode::FromString(
                          "modules:\n  placerec: {type: placerec, database: \"" + db_path + "\", window_size: 6}\n",
                          "placerec_test.yaml"),
                      true);
  runtime::RunOptions opt;
  opt.mode = runtime::RunOptions::Mode::kLockstep;
  opt.replay_log = log;
  opt.record_path = std::string(MAPLOC_BINARY_DIR) + "/tests/placerec_node_out.lcm";
  opt.progress = false;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  int matches = 0, near = 0;
  runtime::LogEvent ev;
  for (runtime::LogReader r(opt.record_path); r.Next(&ev);) {
    if (ev.channel != "PLACE_MATCH") continue;
    place_match_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    const int frame = static_cast<int>((m.utime - 1000000) / 100000);
    CHECK(frame != 21);
    CHECK(m.num_top >= 1);
    const int node = m.top_node_ids[0];
    REQUIRE(node >= 0);
    REQUIRE(node < static_cast<int>(db.size()));
    // Consecutive frames of KITTI 06 are ~1.2 m apart: a node within 2 frames is the same place.
    if (std::abs(db.node(static_cast<size_t>(node)).source_frame - frame) <= 2) ++near;
    ++matches;
  }
  CHECK(matches == written - 1);
  CHECK(near >= (matches * 8) / 10);
}

TEST_CASE("placerec parameters are read strictly through the parameter archive", "[placerec][config]") {
  using runtime::ConfigNode;
  using runtime::ReadParams;
  const ConfigNode ok = ConfigNode::FromString(
      "spacing_m: 3\nnum_cameras: 6\ndird: {mode: compat, work_height: 240}\n", "placedb.yaml");
  PlaceDbBuildParams b;
  ReadParams(ok, &b);
  ok.CheckAllUsed();
  CHECK(b.spacing_m == 3.0);
  CHECK(b.num_cameras == 6);
  CHECK(b.dird.mode == DirdMode::kCompat);
  CHECK(b.dird.work_height == 240);
  CHECK(b.dird.work_width == DirdParams{}.work_width);
  std::string why;
  CHECK(b.Validate(&why));
  CHECK(params::Check(MatcherParams{}).empty());
  CHECK(params::Check(PlaceDbFitParams{}).empty());
  CHECK(params::Check(PatchSadParams{}).empty());

  MatcherParams m;
  ReadParams(ConfigNode::FromString("sequence_speeds: [1, 2]\nnum_top: 10\n", "m.yaml"), &m);
  CHECK(m.sequence_speeds == std::vector<double>{1.0, 2.0});
  CHECK(m.num_top == 10);
  const ConfigNode typo = ConfigNode::FromString("window_sise: 4\n", "m.yaml");
  ReadParams(typo, &m);
  REQUIRE_THROWS_WITH(typo.CheckAllUsed(), Catch::Contains("m.yaml:1") && Catch::Contains("window_size"));
  REQUIRE_THROWS_WITH(ReadParams(ConfigNode::FromString("num_top: 99\n", "m.yaml"), &m),
                      Catch::Contains("m.yaml:1") && Catch::Contains("num_top") && Catch::Contains("[1, 32]"));
  REQUIRE_THROWS_WITH(ReadParams(ConfigNode::FromString("min_margin: wide\n", "m.yaml"), &m),
                      Catch::Contains("m.yaml:1") && Catch::Contains("expected a number"));
  REQUIRE_THROWS_WITH(ReadParams(ConfigNode::FromString("dird: {pooling: dence}\n", "p.yaml"), &b),
                      Catch::Contains("p.yaml:1") && Catch::Contains("dense"));
}
