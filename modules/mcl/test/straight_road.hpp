#pragma once
// The road field of a straight east-west road y = 0 for the filter tests: 0.5 m cells from
// (-100, -100) m, 400 rows (200 m across), `cols` columns (the road runs from x = -100 m to
// x = -100 + 0.5 cols m); the distance to the road is |y|, every cell on the road is on road.
#include <cmath>

#include "maploc/mcl/road_field.hpp"

namespace maploc::mcl::test {

inline OwnedRoadField StraightRoadField(int cols) {
  return OwnedRoadField::FromFunction(
      -100.0, -100.0, 0.5, cols, 400, [](double, double y) { return static_cast<float>(std::abs(y)); },
      [](double, double) { return 0.0; });
}

}  // namespace maploc::mcl::test
