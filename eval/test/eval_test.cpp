#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>

#include "maploc/common/error.hpp"
#include "maploc/eval/error_stats.hpp"
#include "maploc/eval/plot.hpp"
#include "maploc/eval/trajectory.hpp"
#include "maploc/eval/trajectory_io.hpp"

using namespace maploc;
using namespace maploc::eval;

namespace {
// A planar drive of `n` 1.05 m steps turning by `turn_rad` per step.
std::vector<SE2> Drive(int n, double turn_rad, double scale = 1.0) {
  std::vector<SE2> t{SE2()};
  for (int i = 1; i < n; ++i) t.push_back(t.back() * SE2(1.05 * scale, 0.0, turn_rad));
  return t;
}
std::string ReadAll(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("the KITTI segment metric is zero for a perfect estimate and the scale error for a scaled one") {
  const auto gt = Drive(1000, 0.002);
  const SegmentErrors exact = KittiSegmentErrors(gt, gt);
  REQUIRE(exact.segments > 0);
  REQUIRE(exact.t_rel_pct == Approx(0.0).margin(1e-9));
  // The rotation angle comes from acos of the trace: resolution ~1e-8 rad near zero.
  REQUIRE(exact.r_rel_deg_per_m == Approx(0.0).margin(1e-7));
  // 2% too long steps on a straight drive: every segment is 2% of its ground-truth length off,
  // which overshoots the nominal length by less than one 1.05 m step.
  const SegmentErrors scaled = KittiSegmentErrors(Drive(1000, 0.0, 1.02), Drive(1000, 0.0));
  REQUIRE(scaled.t_rel_pct > 2.0);
  REQUIRE(scaled.t_rel_pct < 2.0 * (1 + 1.05 / 100));
  REQUIRE(scaled.r_rel_deg_per_m == Approx(0.0).margin(1e-7));
  // Too short for a 100 m segment.
  REQUIRE(KittiSegmentErrors(Drive(50, 0.0), Drive(50, 0.0)).segments == 0);
}

TEST_CASE("the planar KITTI metric equals the 3D one on the same poses") {
  const auto gt = Drive(900, 0.003), est = Drive(900, 0.0031, 0.99);
  Trajectory gt3, est3;
  for (const auto& p : gt) gt3.push_back(FromSE2(p));
  for (const auto& p : est) est3.push_back(FromSE2(p));
  const SegmentErrors a = KittiSegmentErrors(est, gt), b = KittiSegmentErrors(est3, gt3);
  REQUIRE(a.segments == b.segments);
  REQUIRE(a.t_rel_pct == b.t_rel_pct);
  REQUIRE(a.r_rel_deg_per_m == b.r_rel_deg_per_m);
  REQUIRE(a.t_rel_pct > 0.5);
}

TEST_CASE("error statistics skip NaN and give Table 1's columns") {
  const ErrorStats s = SummarizeErrors({1.0, 2.0, 3.0, NAN, 10.0});
  REQUIRE(s.n == 4);
  REQUIRE(s.mean == Approx(4.0));
  REQUIRE(s.median == Approx(2.0));
  REQUIRE(s.max == Approx(10.0));
  REQUIRE(s.rmse == Approx(std::sqrt(114.0 / 4)));
  const ErrorStats none = SummarizeErrors({NAN});
  REQUIRE(none.n == 0);
  REQUIRE(std::isnan(none.mean));
}

TEST_CASE("TUM files: planar poses with a validity mask, 3D poses with their quaternion") {
  const std::string dir = std::filesystem::temp_directory_path() / "maploc_eval_test";
  std::filesystem::create_directories(dir);
  const std::vector<bool> valid{false, true};
  WriteTumTrajectory(dir + "/p.tum", {0.0, 0.1}, {SE2(1, 2, 0.0), SE2(3.5, -4.25, M_PI / 2)}, &valid);
  REQUIRE(ReadAll(dir + "/p.tum") == "0.100000 3.5000 -4.2500 0 0 0 0.70710678 0.70710678\n");
  WriteTumTrajectory(dir + "/t.tum", {}, Trajectory{FromSE2(SE2(1, 2, 0.0))});
  REQUIRE(ReadAll(dir + "/t.tum") ==
          "0.000000 1.000000 2.000000 0.000000 0.000000000 0.000000000 0.000000000 1.000000000\n");
  REQUIRE_THROWS_AS(WriteTumTrajectory(dir + "/missing/x.tum", {}, Trajectory{}), Error);
}

TEST_CASE("the plotter writes the series and the trajectory figures") {
  const std::string dir = std::filesystem::temp_directory_path() / "maploc_eval_test";
  std::filesystem::create_directories(dir);
  PlotSeries(dir + "/s.png", "title", "x [m]", "y [m]", {Series{"a", {0, 1, 2}, {0, 1, 4}, cv::Scalar(0, 0, 255)}});
  REQUIRE(cv::imread(dir + "/s.png").size() == cv::Size(1400, 800));
  Trajectory est, gt;
  for (const auto& p : Drive(100, 0.01)) est.push_back(FromSE2(p));
  PlotTrajectories(dir + "/t.png", est, gt, "caption");
  REQUIRE(!cv::imread(dir + "/t.png").empty());
}
