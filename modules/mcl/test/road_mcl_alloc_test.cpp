// The long-lived place anchors (road_mcl_anchors.cpp) allocate nothing in the filter step. Own
// executable: it replaces the global operator new to count allocations (count_new.hpp), which
// the ASan build cannot share with the rest of mcl_test.
#include <catch2/catch.hpp>

#include "maploc/mcl/road_mcl.hpp"
#include "maploc/testing/count_new.hpp"
#include "straight_road.hpp"

using namespace maploc;
using namespace maploc::mcl;

TEST_CASE("the long-lived anchors allocate nothing in the filter step", "[mcl][anchors]") {
  // A match every 100 m on the straight road: anchors join the ring, leave the window, are scored
  // and forgotten over and over. After a warm-up the steps allocate no more with the ring on than
  // with it off (the ring, path and per-anchor arrays are reserved at construction). The window is
  // capped by its point count (50 < 100 m at 1 m spacing): its length in VO units follows the
  // cloud's scale estimate, and a window one point longer than ever before grows the chamfer
  // loop's bent-window table once (road_mcl.cpp) whichever way the scale moved; the two runs are
  // different random realisations, so such a growth may fall in either (2 seen in the run without
  // the ring): the ring must add none, on <= off. An allocation per kept anchor would add at
  // least five (a match every 100 m over the counted 500 steps).
  auto allocs = [](int far_anchors) {
    OwnedRoadField road = test::StraightRoadField(2400);  // 1.2 km east-west road y = 0
    RoadMclParams p;
    p.num_particles = 200;
    p.seed = 3;
    p.far_anchors = far_anchors;
    p.place_evidence_once = false;  // the kept anchors weigh the main cloud only with it off
    p.max_window_points = 50;
    RoadMcl mcl(p, road.field);
    auto step = [&](int i) {
      FilterInput in;
      in.utime = i * 100000;
      in.has_vo = i > 0;
      in.vo.utime = in.utime;
      in.vo.dx = 1.0;
      if (i % 100 == 0) {
        in.has_place = true;
        in.place.node_id = i / 100;
        in.place.x = i;
        in.place.probability = 0.9;
        in.place.confident = true;
        in.place.on_road = true;
      }
      mcl.Update(in);
    };
    for (int i = 0; i <= 600; ++i) step(i);
    maploc::testing::g_allocs = 0;
    maploc::testing::g_counting = true;
    for (int i = 601; i <= 1100; ++i) step(i);
    maploc::testing::g_counting = false;
    return maploc::testing::g_allocs.load();
  };
  const long off = allocs(0), on = allocs(8);
  INFO("allocations over 500 steps: off " << off << ", on " << on);
  CHECK(on <= off);
}
