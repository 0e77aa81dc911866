#pragma once
// Synthetic worlds with a known answer for the Path-Map MCL: a straight or curved path, point
// features beside it, a vehicle driving the path with a lane offset, noisy odometry (reported
// with its true covariance) and noisy landmark observations. Used by the tests and by
// `maploc bench pathmap`; every noise level is a parameter so tests derive bounds from them.
#include <cstdint>
#include <vector>

#include "maploc/common/se2.hpp"
#include "maploc/mcl/pathmap/measurement.hpp"
#include "maploc/mcl/pathmap/path_map.hpp"
#include "maploc/mcl/pathmap/pathmap_mcl.hpp"

namespace maploc::pathmap {

struct SyntheticParams {
  bool curved = false;             // false: straight line along +x; true: sinusoidal curvature
  double length_m = 400.0;         // path length [m]
  double curve_radius_m = 40.0;    // minimum turning radius of the curved path [m]
  double curve_period_m = 200.0;   // period of the curvature [m]
  double node_spacing_m = 2.0;     // Path-Map node spacing [m]
  double step_m = 1.0;             // vehicle travel per odometry step [m]
  double lateral_offset_m = 0.0;   // vehicle offset left of the path (lane) [m]
  double feature_spacing_m = 15.0;  // one feature every this much path [m], <= 0: none
  double feature_offset_m = 5.0;   // alternately left / right of the path [m]
  double feature_map_sigma_m = 0.2;  // map feature position error (and its stated std) [m]
  double odom_trans_sigma_per_m = 0.02;  // odometry translation noise [m/m]
  double odom_heading_sigma_deg_per_m = 0.1;  // [deg/m]
  double landmark_range_m = 25.0;  // features within this range are observed [m]
  double landmark_sigma_m = 0.2;   // observation noise (and its stated std) [m]
  double feature_width_m = 0.3;    // map and observed width [m]
  uint64_t seed = 7;
};

struct SyntheticWorld {
  PathMapData map;
  std::vector<SE2> truth;                           // T_map_body at every step (truth[0]: start)
  std::vector<OdometryStep> odometry;               // odometry[k]: truth[k] -> truth[k + 1]
  std::vector<std::vector<LandmarkObs>> landmarks;  // landmarks[k]: observed at truth[k + 1]
};

SyntheticWorld MakeSyntheticWorld(const SyntheticParams& params);

}  // namespace maploc::pathmap
