#pragma once
// A map feature at (x, y) with its covariance, class and width: the Path-Map tests' worlds.
#include <Eigen/Core>

#include "maploc/common/map_feature.hpp"

namespace maploc::pathmap::test {

inline MapFeature Feature(double x, double y, const Eigen::Matrix2d& cov_m2, int8_t class_id, double width_m) {
  MapFeature f;
  f.p_map = {x, y};
  f.cov_m2 = cov_m2;
  f.class_id = class_id;
  f.width_m = width_m;
  return f;
}

}  // namespace maploc::pathmap::test
