// Map-only global localisation (RoadMcl's global_* parameters, road_mcl_global.cpp) on a real
// drive: `maploc eval` of the bundled KITTI 07 drive (data/kitti_07_drive: real ground truth and
// the real OSM extract around it, 694 m) without any place match, start pose or fix.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "maploc/common/build_paths.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/runtime/subprocess.hpp"
#include "bundled_drive.hpp"

using namespace maploc;
using maploc::mcl::RoadMclParams;

namespace {

const std::string& kDrive = mcl::test::kKitti07Drive;

// The number after "key": in the last RESULT line; NaN for null.
double ResultValue(const std::string& out, const std::string& key) {
  const size_t r = out.rfind("RESULT {");
  REQUIRE(r != std::string::npos);
  const size_t k = out.find("\"" + key + "\": ", r);
  REQUIRE(k != std::string::npos);
  const char* v = out.c_str() + k + key.size() + 4;
  return std::string(v, 4) == "null" ? NAN : std::atof(v);
}

std::string Eval(const std::string& name, const std::vector<std::string>& extra) {
  std::vector<std::string> argv = {std::string(MAPLOC_BINARY_DIR) + "/bin/maploc", "eval", "--data", kDrive, "--seq", "07",
                                   "--pr-rate", "0", "--no-png", "--seed", "1",
                                   "--out", std::string(MAPLOC_BINARY_DIR) + "/mcl_global_test_data/" + name,
                                   "--config", std::string(MAPLOC_SOURCE_DIR) + "/config/kitti_stereo.yaml",
                                   "--param", "modules.vo.calib=" + std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/calib.txt"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  const runtime::ProcessResult r = runtime::RunCaptured(argv, 600);
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  return r.out;
}

// When the road shape can first decide, from the ground truth (KITTI poses, 10 Hz frames): the
// search starts once global_start_m are driven. A straight fits every road of the extract, one
// turn (an L) every corner with that angle; two turns and the road between them (a Z or a U)
// single out a pair of corners. A turn: more than 45 deg of heading change within 30 m of travel;
// the second one starts after the first. The pair is judged on full windows once the vehicle has
// driven one tracker window (window_length_m) past the second turn. Returns that time [s].
double ShapeDecidesBy(const RoadMclParams& p) {
  std::ifstream f(kDrive + "/kitti_odometry_ground_truth/poses/07.txt");
  REQUIRE(f.good());
  std::vector<double> travel, yaw;
  double px = 0, pz = 0, acc = 0;
  for (std::string line; std::getline(f, line);) {
    std::istringstream s(line);
    double m[12];
    for (double& v : m) s >> v;
    const double x = m[3], z = m[11];  // camera frame: x right, z forward, y down
    if (!travel.empty()) acc += std::hypot(x - px, z - pz);
    px = x; pz = z;
    travel.push_back(acc);
    yaw.push_back(std::atan2(m[2], m[10]));
  }
  REQUIRE(travel.size() > 100);
  // The first frame after which the heading has turned > 45 deg within 30 m, looking back no
  // further than travel `from` [m].
  const auto next_turn = [&](double from) -> size_t {
    for (size_t i = 1, j = 0; i < travel.size(); ++i) {
      while (j < i && (travel[i] - travel[j] > 30.0 || travel[j] < from)) ++j;
      if (j < i && std::abs(std::remainder(yaw[i] - yaw[j], 2.0 * M_PI)) > M_PI / 4) return i;
    }
    return 0;
  };
  const size_t first = next_turn(p.global_start_m);
  REQUIRE(first > 0);
  const size_t second = next_turn(travel[first]);
  REQUIRE(second > first);
  for (size_t i = second; i < travel.size(); ++i)
    if (travel[i] >= travel[second] + p.window_length_m) return 0.1 * static_cast<double>(i);
  return 0.1 * static_cast<double>(travel.size());
}

}  // namespace

TEST_CASE("without place matches, prior or fix the filter localises from the whole map", "[mcl][global]") {
  const RoadMclParams p;
  const double t_bound = ShapeDecidesBy(p);
  INFO("the road shape decides by " << t_bound << " s");
  SECTION("the map-wide search localises once the road shape decides, and holds") {
    const std::string out = Eval("search", {});
    const double ttl = ResultValue(out, "time_to_localize_s");
    // eval's time to localize starts at the filter's first OK (error < 10 m held 30 s from then).
    REQUIRE(std::isfinite(ttl));
    CHECK(ttl <= t_bound);
    // The search says OK only on the right road: on its first OK frame the estimate is already
    // within the localisation threshold (10 m), not on a look-alike corner hundreds of metres off.
    CHECK(ResultValue(out, "first_ok_error_m") < 10.0);
    // After the decision the tracker holds the error under the localisation threshold (10 m) for
    // the rest of the drive, and the mean within 3 sigma_c of the window likelihood (a cloud
    // whose mean cost exceeds that carries < e^-4.5 of a fitting one's weight).
    CHECK(ResultValue(out, "max_m") < 10.0);
    CHECK(ResultValue(out, "mean_m") < 3.0 * p.chamfer_sigma_m);
  }
  SECTION("the search off: never localised") {
    const std::string out = Eval("search_off", {"--param", "road.global_init=false"});
    CHECK(std::isnan(ResultValue(out, "time_to_localize_s")));
    CHECK(std::isnan(ResultValue(out, "first_ok_error_m")));
  }
}
