// Off the map: `--unmap` cuts the bundled KITTI 07 extract (data/kitti_07_drive) along a stretch of
// the drive, and the road filter drives through the stretch on VO without being captured by the
// roads beside it; with its off-map test switched off (off_map_enter_m = 0) it is.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>

#include <unistd.h>

#include "maploc/common/build_paths.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/sim/scenario.hpp"
#include "bundled_drive.hpp"
#include "replay.hpp"
#include "unmap.hpp"

using namespace maploc;
using namespace maploc::mcl;
namespace fs = std::filesystem;

namespace {

const std::string& kData = test::kKitti07Drive;
const std::string& kOsm = test::kKitti07Osm;
constexpr double kStartM = 200.0, kLengthM = 250.0, kRadiusM = 12.0;

// One folder per process (ctest runs this file's test cases as parallel processes, and each
// writes the cut extract), removed when the process ends.
std::string WorkDir() {
  static const struct Dir {
    fs::path d = fs::path(MAPLOC_BINARY_DIR) / ("mcl_offmap_test_data_" + std::to_string(getpid()));
    Dir() { fs::create_directories(d); }
    ~Dir() {
      std::error_code ec;
      fs::remove_all(d, ec);
    }
  } dir;
  return dir.d.string();
}

struct CutDrive {
  std::shared_ptr<const map::Map> full, cut;
  Drive drive;
};

const CutDrive& Cut() {
  static const CutDrive c = [] {
    CutDrive x;
    x.full = std::make_shared<const map::Map>(map::Map::Compile(kOsm, map::MapParams{}));
    x.drive = LoadDrive(kData, "07", *x.full);
    const std::string out = WorkDir() + "/unmapped_07.osm";
    WriteUnmappedOsm(kOsm, *x.full, x.drive, {{kStartM, kLengthM}}, kRadiusM, out);
    x.cut = std::make_shared<const map::Map>(map::Map::Compile(out, map::MapParams{}));
    return x;
  }();
  return c;
}

// Longest time with error > 20 m (the capture) and the largest error, over the frames on
// which the filter reports an estimate.
struct Errors {
  double capture_s = 0, max_m = 0, max_after_m = 0;
};

Errors Run(double off_map_enter_m, double pr_rate_hz, uint64_t seed) {
  const CutDrive& c = Cut();
  ScenarioParams sp;
  sp.pr_rate_hz = pr_rate_hz;
  sp.seed = seed;
  const std::string log = WorkDir() + "/offmap_" + std::to_string(seed) + "_" + std::to_string(pr_rate_hz) + ".lcmlog";
  GenerateScenario(c.drive, *c.cut, sp, log);  // the place labels follow the cut map
  RoadMclParams p;
  p.seed = seed;
  p.off_map_enter_m = off_map_enter_m;
  RoadMcl f(p, FieldFromMap(*c.cut));
  const ReplayResult r = ReplayLog(log, {&f}, {"road"});
  Errors e;
  double above_since = NAN;
  for (const StepRecord& s : r.steps) {
    if (s.out[0].state == FilterState::kNotInitialized) continue;
    const double err = std::hypot(s.out[0].x - s.gt.x, s.out[0].y - s.gt.y);
    e.max_m = std::max(e.max_m, err);
    if (s.distance_m > kStartM + kLengthM + 50.0) e.max_after_m = std::max(e.max_after_m, err);
    if (err > 20.0 && std::isnan(above_since)) above_since = s.t_s;
    if (!std::isnan(above_since)) e.capture_s = std::max(e.capture_s, s.t_s - above_since);
    if (err <= 20.0) above_since = NAN;
  }
  return e;
}

}  // namespace

TEST_CASE("unmap removes the roads along the stretch and only there", "[mcl][offmap]") {
  const CutDrive& c = Cut();
  int inside = 0, inside_far = 0, outside = 0, outside_near = 0;
  for (size_t i = 0; i < c.drive.T_map_body.size(); ++i) {
    const double d = c.drive.distance_m[i];
    const Eigen::Vector2d q = c.drive.T_map_body[i].translation();
    const double dc = c.cut->distance().Distance(q.x(), q.y());
    const double df = c.full->distance().Distance(q.x(), q.y());
    // Inside (away from the ends by the cut radius): every road within kRadiusM of the path is
    // gone; the 2 m subdivision and the raster's cell leave at most 2.5 m of it.
    if (d > kStartM + kRadiusM && d < kStartM + kLengthM - kRadiusM) {
      ++inside;
      inside_far += dc >= kRadiusM - 2.5;
    }
    // Outside, farther than the radius plus the subdivision from the stretch: the same roads. The
    // raster spans the remaining roads, so its cells may be placed differently: one cell's worth.
    if (d < kStartM - kRadiusM - 2.0 || d > kStartM + kLengthM + kRadiusM + 2.0) {
      ++outside;
      outside_near += std::abs(dc - df) <= c.full->distance().resolution_m();
    }
  }
  REQUIRE(inside > 100);
  CHECK(inside_far == inside);
  // The far end of 07 comes back near the stretch's start (the loop closes): those frames may see
  // the cut too, the rest sees the full map.
  CHECK(outside_near > 0.85 * outside);
  INFO("outside " << outside << " unchanged " << outside_near);
  // The automatic origin (the extract's bounding box) is the same: the map frames agree.
  const Eigen::Vector2d p0 = c.drive.T_map_body.front().translation();
  CHECK((c.cut->projection().Forward(c.full->projection().Reverse(p0)) - p0).norm() < 1e-6);
}

TEST_CASE("an unmapped stretch does not capture the road filter", "[mcl][offmap]") {
  // Off the map the estimate dead-reckons: over the 250 m stretch the simulated VO (2.5 % of
  // distance, 0.017 deg/m heading-rate error at 1 sigma, scenario.hpp) drifts by about 6 m along
  // and 9 m across at 1 sigma, so 20 m is the capture bound of the issue and 30 m the largest error
  // a dead-reckoned cloud reaches at 2 sigma; 50 m past the stretch the road has pulled it back.
  for (uint64_t seed : {1, 2}) {
    INFO("seed " << seed);
    const Errors on = Run(4.0, 1.0, seed);
    CHECK(on.capture_s <= 20.0);
    CHECK(on.max_m <= 30.0);
    CHECK(on.max_after_m <= 10.0);
  }
}
