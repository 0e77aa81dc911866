// Road fit lost (RoadMclParams fit_lost_*): without place matches, a cloud on the wrong road is
// noticed from the road shape and the filter starts again from nothing, instead of reporting OK
// beside the roads for the rest of the drive. The bundled KITTI 07 drive (data/kitti_07_drive:
// real ground truth on the real OSM extract around it), the simulated stereo VO, no place match.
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

using namespace maploc;
using namespace maploc::mcl;
namespace fs = std::filesystem;

namespace {

struct World {
  std::shared_ptr<const map::Map> map;
  Drive drive;
  std::string log;
};

// The scenario log, once per process, in a folder removed when the process ends (ctest runs the
// cases as parallel processes).
const World& TheWorld() {
  static const struct Holder {
    fs::path dir = fs::path(MAPLOC_BINARY_DIR) / ("mcl_fit_lost_test_data_" + std::to_string(getpid()));
    World w;
    Holder() {
      fs::create_directories(dir);
      w.map = std::make_shared<const map::Map>(map::Map::Compile(test::kKitti07Osm, map::MapParams{}));
      w.drive = LoadDrive(test::kKitti07Drive, "07", *w.map);
      ScenarioParams sp;
      sp.pr_rate_hz = 0.0;
      sp.seed = 1;
      w.log = (dir / "fit_lost_07.lcmlog").string();
      GenerateScenario(w.drive, *w.map, sp, w.log);
    }
    ~Holder() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } h;
  return h.w;
}

struct Outcome {
  int64_t restarts = 0;
  double wrong_ok_s = 0;        // time reported OK with error > 20 m (the capture bound)
  double right_ok_s = 0;        // time reported OK within 10 m (the localisation threshold)
  bool ended_ok_wrong = false;  // the last step reports OK more than 20 m off
};

// Starts the filter from the ground-truth pose `start_m` metres along the drive (0: the true start)
// with a tight prior, then replays the whole drive.
Outcome Run(double start_m, double fit_lost_travel_m) {
  const World& w = TheWorld();
  size_t i0 = 0;
  while (i0 + 1 < w.drive.distance_m.size() && w.drive.distance_m[i0] < start_m) ++i0;
  RoadMclParams p;
  p.seed = 1;
  p.fit_lost_travel_m = fit_lost_travel_m;
  RoadMcl f(p, FieldFromMap(*w.map));
  FilterInput first;
  first.has_pose_prior = true;
  const SE2& s = w.drive.T_map_body[i0];
  first.pose_prior.x = s.x;
  first.pose_prior.y = s.y;
  first.pose_prior.heading_rad = s.theta;
  first.pose_prior.sigma_m = 1.0;
  first.pose_prior.heading_sigma_rad = 0.02;
  f.Update(first);
  REQUIRE(f.state() != FilterState::kNotInitialized);
  const ReplayResult r = ReplayLog(w.log, {&f}, {"road"});
  REQUIRE(r.steps.size() > 100);
  Outcome o;
  for (size_t k = 1; k < r.steps.size(); ++k) {
    const StepRecord& st = r.steps[k];
    const double dt = st.t_s - r.steps[k - 1].t_s;
    if (st.out[0].state != FilterState::kOk) continue;
    const double err = std::hypot(st.out[0].x - st.gt.x, st.out[0].y - st.gt.y);
    if (err > 20.0) o.wrong_ok_s += dt;
    if (err < 10.0) o.right_ok_s += dt;
  }
  const FilterOutput& last = r.steps.back().out[0];
  o.ended_ok_wrong = last.state == FilterState::kOk &&
                     std::hypot(last.x - r.steps.back().gt.x, last.y - r.steps.back().gt.y) > 20.0;
  o.restarts = f.fit_lost_restarts();
  return o;
}

}  // namespace

TEST_CASE("without place matches a cloud on the wrong road starts again from the map", "[mcl][global]") {
  const RoadMclParams defaults;
  REQUIRE(defaults.fit_lost_travel_m > 0);
  SECTION("started at a place 350 m further along the drive: the road fit is lost, the filter restarts") {
    const Outcome on = Run(350.0, defaults.fit_lost_travel_m);
    const Outcome off = Run(350.0, 0.0);
    INFO("on: restarts " << on.restarts << ", OK > 20 m off " << on.wrong_ok_s << " s; off: OK > 20 m off "
                         << off.wrong_ok_s << " s");
    // Off: the cloud follows the VO beside the roads and says OK, wrong, to the end of the drive.
    CHECK(off.restarts == 0);
    CHECK(off.ended_ok_wrong);
    // On: it restarts once the quiet distance since the start pose has passed (fit_lost_quiet_m).
    // The map-wide search may decide on a look-alike road again (this drive: after 100 m of its
    // window, 838 m off); that fit is lost too, so the drive does not end in a wrong OK, and the
    // time said OK on a wrong road is shorter than without the mechanism.
    CHECK(on.restarts >= 1);
    CHECK_FALSE(on.ended_ok_wrong);
    CHECK(on.wrong_ok_s < off.wrong_ok_s);
  }
  SECTION("started at the true pose: the road fits all along and the filter never restarts") {
    const Outcome on = Run(0.0, defaults.fit_lost_travel_m);
    CHECK(on.restarts == 0);
    CHECK(on.wrong_ok_s == 0.0);
    CHECK(on.right_ok_s > 60.0);
  }
}
