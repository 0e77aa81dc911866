// Place hypotheses of the road filter (road_mcl_hypotheses.cpp) on a real drive and map: the
// whole KITTI 07 drive bundled in data/kitti_07_drive (ground truth, RTK GPS, OSM extract), with
// simulated VO and place matches whose aliasing comes in bursts (the same look-alike place for
// seconds in a row, sim/src/scenario.cpp).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "../src/chamfer_kernels.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/sim/scenario.hpp"
#include "bundled_drive.hpp"
#include "replay.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {

const std::string& kDrive = test::kKitti07Drive;

const map::Map& Map07() {
  static const map::Map m = map::Map::Compile(test::kKitti07Osm, map::MapParams{});
  return m;
}

// Largest error of a filter from the first frame it is within 10 m of the truth on [m].
double MaxErrorAfterLocalized(const ReplayResult& r, size_t fi) {
  bool localized = false;
  double max_e = 0;
  for (const StepRecord& s : r.steps) {
    const FilterOutput& o = s.out[fi];
    if (o.state == FilterState::kNotInitialized) continue;
    const double e = std::hypot(o.x - s.gt.x, o.y - s.gt.y);
    localized = localized || e < 10.0;
    if (localized) max_e = std::max(max_e, e);
  }
  return localized ? max_e : INFINITY;
}

// Longest run of consecutive place matches farther than `far_m` from the truth.
int LongestAliasedRun(const ReplayResult& r, double far_m) {
  int run = 0, longest = 0;
  for (const PlaceRecord& p : r.places) {
    run = p.err_m >= far_m ? run + 1 : 0;
    longest = std::max(longest, run);
  }
  return longest;
}

}  // namespace

TEST_CASE("an aliasing burst does not capture the road filter (KITTI 07 on its OSM extract)", "[mcl][hypotheses]") {
  const Drive drive = LoadDrive(kDrive, "07", Map07());
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_hypotheses_07_burst.lcmlog";
  ScenarioParams sp;
  sp.pr_rate_hz = 1.0;
  sp.pr_alias = 0.3;          // 30 % of the matches wrong ...
  sp.pr_alias_burst_s = 5.0;  // ... in runs of five: one look-alike node repeated while driving on
  sp.seed = 1;
  GenerateScenario(drive, Map07(), sp, log_path);

  RoadMclParams on;  // defaults: place hypotheses on
  RoadMclParams off = on;
  off.hypothesis_particles = 0;  // the mutual check re-initialises instead
  RoadMcl with(on, FieldFromMap(Map07()));
  RoadMcl without(off, FieldFromMap(Map07()));
  const ReplayResult r = ReplayLog(log_path, {&with, &without}, {"hypotheses", "mutual_check"});
  REQUIRE(r.decode_errors == 0);
  // The drive has bursts longer than the mutual check's count: 3 consecutive confident matches of
  // one node, consistent with each other (the same place), every one >= pr_alias_min_m away.
  REQUIRE(LongestAliasedRun(r, sp.pr_alias_min_m) >= on.mutual_check_count);

  // A captured estimate sits at a look-alike place: >= pr_alias_min_m (50 m) from the truth less
  // the init spread of 3 init_sigma_m (21 m), i.e. > 29 m. A tracking one is held by the place
  // anchors to a few place_sigma_m (3 m) plus the along-track VO drift between matches (2.5 % of
  // the ~10 m driven per match). 20 m separates the two with margin on both sides.
  const double bound_m = 20.0;
  const double e_with = MaxErrorAfterLocalized(r, 0), e_without = MaxErrorAfterLocalized(r, 1);
  INFO("max error after localized: hypotheses " << e_with << " m, mutual check " << e_without << " m; re-inits "
                                                << r.steps.back().out[0].reinit_count << " / "
                                                << r.steps.back().out[1].reinit_count);
  CHECK(e_with < bound_m);
  // The same drive captures the mutual check: the scenario exercises the mechanism.
  CHECK(e_without > bound_m);
}

TEST_CASE("a run with place hypotheses alive gives the same poses with every chamfer kernel", "[mcl][hypotheses][chamfer]") {
  // Sparse, bursty aliasing keeps 200-particle hypotheses alive for long stretches: clouds whose
  // size is no multiple of the 16 AVX-512 lanes, with their particles in several window bins. The
  // kernels compute every cost with the scalar loop's operations in its order, so the whole run,
  // pose by pose, must not depend on the kernel (kernels this CPU lacks fall back to the scalar
  // loop and match trivially).
  const Drive drive = LoadDrive(kDrive, "07", Map07());
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_hypotheses_07_kernels.lcmlog";
  ScenarioParams sp;
  sp.pr_rate_hz = 0.2;
  sp.pr_alias = 0.3;
  sp.pr_alias_burst_s = 5.0;
  sp.seed = 2;
  GenerateScenario(drive, Map07(), sp, log_path);
  struct Guard {
    ~Guard() { SetChamferKernel(ChamferKernel::kAuto); }
  } guard;
  std::vector<ReplayResult> runs;
  for (ChamferKernel kernel : {ChamferKernel::kScalar, ChamferKernel::kAvx2, ChamferKernel::kAvx512}) {
    SetChamferKernel(kernel);
    RoadMcl mcl(RoadMclParams{}, FieldFromMap(Map07()));
    runs.push_back(ReplayLog(log_path, {&mcl}, {ChamferKernelName(kernel)}));
    REQUIRE(runs.back().decode_errors == 0);
  }
  for (size_t k = 1; k < runs.size(); ++k) {
    REQUIRE(runs[k].steps.size() == runs[0].steps.size());
    size_t differ = 0;
    for (size_t i = 0; i < runs[0].steps.size(); ++i) {
      const FilterOutput &a = runs[0].steps[i].out[0], &b = runs[k].steps[i].out[0];
      if (a.x == b.x && a.y == b.y && a.heading_rad == b.heading_rad && a.state == b.state) continue;
      if (differ++ == 0) UNSCOPED_INFO(runs[k].filter_names[0] << " first differs at step " << i << ": (" << b.x << ", "
                                                               << b.y << ") vs scalar (" << a.x << ", " << a.y << ")");
    }
    CHECK(differ == 0);
  }
}
