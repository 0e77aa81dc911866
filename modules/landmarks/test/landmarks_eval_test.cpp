// `maploc landmarks eval` on a simulated log with ground truth: the scoring must see what the
// simulator's parameters imply (consistent covariances, confirmed landmarks, rare clutter).
#include <fstream>

#include <catch2/catch.hpp>

#include "landmarks_eval.hpp"
#include "maploc/common/error.hpp"
#include "maploc/config_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "test_util.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::landmarks;

namespace {

template <class T>
void WriteMsg(runtime::LogWriter* w, const std::string& channel, const T& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  w->Write(m.utime, channel, b.data(), b.size());
}

}  // namespace

TEST_CASE("landmarks eval scores a simulated log against its truth", "[landmarks][eval]") {
  SimParams sp;
  sp.seed = 21;
  sp.clutter_density = 0.001;
  sp.odo_sigma_xy_m = 0.02;
  sp.odo_sigma_heading_rad = 0.002;
  Simulator sim(sp);
  const std::string dir = std::string(MAPLOC_BINARY_DIR) + "/tests/";
  const std::string log = dir + "landmarks_eval_in.lcm", csv = dir + "landmarks_eval_features.csv";
  {
    std::ofstream f(csv);
    f << "x_m,y_m,class_id\n";
    for (int k = 0; k < sim.num_landmarks(); ++k)
      f << sim.LandmarkWorld(k).x() << "," << sim.LandmarkWorld(k).y() << "," << sim.LandmarkClass(k) << "\n";
  }
  {
    runtime::LogWriter w(log);
    int64_t prev = 0;
    for (int s = 0; s < 400; ++s) {
      const SimScan& scan = sim.Next();
      ground_truth_t gt{};
      gt.utime = scan.obs.utime;
      gt.seq = s;
      gt.x = scan.T_world_body.x;
      gt.y = scan.T_world_body.y;
      gt.heading_rad = scan.T_world_body.theta;
      gt.has_map_pose = true;
      WriteMsg(&w, "GROUND_TRUTH", gt);
      landmark_obs_t obs{};
      obs.utime = scan.obs.utime;
      obs.seq = s;
      obs.num = static_cast<int32_t>(scan.obs.detections.size());
      for (const Detection& d : scan.obs.detections) {
        obs.x.push_back(static_cast<float>(d.x_body_m));
        obs.y.push_back(static_cast<float>(d.y_body_m));
        obs.cov.push_back({static_cast<float>(d.cov_body(0, 0)), static_cast<float>(d.cov_body(0, 1)),
                           static_cast<float>(d.cov_body(1, 1))});
        obs.class_id.push_back(static_cast<int8_t>(d.class_id));
        obs.width.push_back(static_cast<float>(d.width_m));
        obs.height.push_back(-1.0f);
      }
      WriteMsg(&w, "LANDMARK_OBS", obs);
      vo_delta_t vo{};
      vo.utime = scan.obs.utime;
      vo.prev_utime = s == 0 ? vo.utime - 100000 : prev;
      prev = vo.utime;
      for (int r = 0; r < 9; ++r) vo.cov_planar[r] = scan.motion.cov_rel(r / 3, r % 3);
      vo.odom_x = scan.motion.T_odom_body.x;
      vo.odom_y = scan.motion.T_odom_body.y;
      vo.odom_heading = scan.motion.T_odom_body.theta;
      WriteMsg(&w, "VO_DELTA", vo);
    }
  }
  NodeParams np;
  np.tracker = test::ParamsFor(sp);
  EvalOptions opt;
  opt.log_path = log;
  const EvalResult r = EvaluateLog(opt, np, ReadTruthFeatures(csv));
  INFO("precision " << r.precision << " recall " << r.recall << " rmse " << r.rmse_m << " nees " << r.mean_nees
                    << " frac99 " << r.frac_nees_99 << " false " << r.distinct_false << " vo invalid "
                    << r.odometry.invalid << " ooo " << r.odometry.out_of_order << " samples " << r.odometry.samples
                    << " no_pose " << r.odometry.no_pose);
  REQUIRE(r.scans == 400);
  REQUIRE(r.scans_no_truth == 0);
  // Consistent filter: 99 % of the samples inside the 0.99 ellipse in expectation; samples of
  // one track are correlated in time, so allow 0.95.
  REQUIRE(r.frac_nees_99 > 0.95);
  REQUIRE(r.mean_nees < 3.0);
  // A landmark in range for 1 s (10 scans = 2N) is confirmed unless it failed twice
  // (q1² ~ 1e-4, see the simulation test); the edge of the range adds a few samples.
  REQUIRE(r.recall > 0.97);
  REQUIRE(r.precision > 0.97);
  REQUIRE(r.distinct_true >= 40);
}

TEST_CASE("landmarks eval rejects malformed truth files and logs", "[landmarks][eval]") {
  const std::string dir = std::string(MAPLOC_BINARY_DIR) + "/tests/";
  {
    std::ofstream f(dir + "lm_bad_header.csv");
    f << "x,y\n1,2\n";
  }
  {
    std::ofstream f(dir + "lm_bad_row.csv");
    f << "x_m,y_m\n1,2\n3,abc\n";
  }
  REQUIRE_THROWS_WITH(ReadTruthFeatures(dir + "lm_bad_header.csv"), Catch::Contains("x_m and y_m"));
  REQUIRE_THROWS_WITH(ReadTruthFeatures(dir + "lm_bad_row.csv"), Catch::Contains(":3: column y_m"));
  REQUIRE_THROWS_AS(ReadTruthFeatures(dir + "does_not_exist.csv"), maploc::Error);
  {
    runtime::LogWriter w(dir + "lm_empty_channels.lcm");
    const uint8_t junk[4] = {1, 2, 3, 4};
    w.Write(1, "OTHER", junk, sizeof(junk));
  }
  EvalOptions opt;
  opt.log_path = dir + "lm_empty_channels.lcm";
  REQUIRE_THROWS_WITH(EvaluateLog(opt, NodeParams{}, {}), Catch::Contains("GROUND_TRUTH"));
}

TEST_CASE("landmarks eval recall counts only features inside the detector range", "[landmarks][eval]") {
  // A standing vehicle, truth features at 10 m and 35 m, the detector (range 30 m, CONFIG
  // lm_range_m as `maploc scenario` writes it) sees the first every scan. The tracker's default
  // max_range_m is 40 m: the 35 m feature cannot be detected, so it is not a tracker miss.
  const std::string dir = std::string(MAPLOC_BINARY_DIR) + "/tests/";
  const std::string log = dir + "landmarks_eval_range.lcm";
  {
    runtime::LogWriter w(log);
    config_t cfg{};
    cfg.utime = 1000000;
    cfg.yaml = "scenario:\n  lm_range_m: 30\n  lm_noise_m: 0.05\n";
    WriteMsg(&w, "CONFIG", cfg);
    for (int s = 0; s < 50; ++s) {
      const int64_t t = 1000000 + 100000 * (s + 1);
      ground_truth_t gt{};
      gt.utime = t;
      gt.seq = s;
      gt.has_map_pose = true;
      WriteMsg(&w, "GROUND_TRUTH", gt);
      landmark_obs_t obs{};
      obs.utime = t;
      obs.seq = s;
      obs.num = 1;
      obs.x = {10.0f};
      obs.y = {0.0f};
      obs.cov = {{0.0025f, 0.0f, 0.0025f}};
      obs.class_id = {1};
      obs.width = {-1.0f};
      obs.height = {-1.0f};
      WriteMsg(&w, "LANDMARK_OBS", obs);
      vo_delta_t vo{};
      vo.utime = t;
      vo.prev_utime = t - 100000;
      vo.cov_planar[0] = vo.cov_planar[4] = 1e-6;
      vo.cov_planar[8] = 1e-8;
      WriteMsg(&w, "VO_DELTA", vo);
    }
  }
  std::vector<TruthFeature> truth = {{Eigen::Vector2d(10.0, 0.0), -1}, {Eigen::Vector2d(35.0, 0.0), -1}};
  NodeParams np;
  REQUIRE(np.tracker.max_range_m > 35.0);
  EvalOptions opt;
  opt.log_path = log;
  const EvalResult r = EvaluateLog(opt, np, truth);
  REQUIRE(r.detection_range_m == Approx(30.0));
  REQUIRE(r.precision == Approx(1.0));
  REQUIRE(r.recall == Approx(1.0));  // the 10 m feature is tracked on every counted scan
  // Told the detector reaches 40 m, the 35 m feature counts and is never tracked: recall ~ 1/2.
  opt.detection_range_m = 40.0;
  const EvalResult r40 = EvaluateLog(opt, np, truth);
  REQUIRE(r40.recall == Approx(0.5).margin(0.01));
}
