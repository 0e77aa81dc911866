#pragma once
// Parameters of the landmark tracker (multi-target tracking of static 2-D landmarks in the
// odometry frame). Every field documents its unit and why the default is what it is.
#include <cmath>
#include <limits>
#include <string>

#include "maploc/common/params.hpp"

namespace maploc::landmarks {

/// How detections are assigned to tracks once gated.
enum class Association {
  /// Optimal one-to-one assignment minimising the summed Mahalanobis distance² (global nearest
  /// neighbour, Hungarian / shortest augmenting path). Default: with closely spaced landmarks
  /// (tree rows, pole pairs) greedy can steal a detection from the track it belongs to and
  /// leave that track with a worse one; the optimal assignment costs well under a millisecond
  /// at 50 tracks x 30 detections, so there is no reason to accept that failure.
  kHungarian,
  /// Greedy in ascending Mahalanobis distance² (what paper B's MCL uses for map matching);
  /// kept as the speed baseline of `maploc bench landmarks`.
  kGreedy,
};

inline params::Choices<Association> AssociationChoices() {
  return {{"hungarian", Association::kHungarian}, {"greedy", Association::kGreedy}};
}

struct TrackerParams {
  // --- Gating and association -------------------------------------------------------------
  double gate_chi2 = 9.21;  // Mahalanobis gate d² [-]: chi-square 2 dof at 0.99 (paper B, algorithms.md §4)
  // The gate probability P_G = 1 - exp(-gate_chi2 / 2) (chi-square CDF, 2 dof) is derived, not a parameter.
  Association association = Association::kHungarian;

  // --- Sensor model -----------------------------------------------------------------------
  double detection_prob = 0.9;      // P_D of a landmark inside the field of view [-]
  double clutter_density = 0.005;   // false detections per m² per scan inside the field of view [1/m²]
  double max_range_m = 40.0;        // tracks beyond this range are not expected to be seen [m]
  double min_range_m = 0.5;         // ... nor closer than this (sensor blind zone) [m]
  double half_fov_rad = 3.14159265358979323846;  // half field of view around the x axis [rad] (pi: all around)
  double default_meas_sigma_m = 0.5;  // std used when a detection's covariance is zero/not PD but finite [m]
  double min_meas_sigma_m = 0.01;     // covariances are floored to this std to keep S invertible [m]

  // --- Motion (odometry) ------------------------------------------------------------------
  // The tracks live in the odometry frame, which drifts from the world; the drift between two
  // scans (the covariance of the relative VO motion) moves every track relative to the vehicle
  // and enters each track as process noise through its lever arm (see tracker.cpp, Predict).
  bool use_motion_noise = true;            // propagate the relative-motion covariance into tracks
  // VO covariances usually model white noise only, while real (and `maploc scenario`) VO has a
  // slowly varying scale error and heading-rate bias that displace a landmark linearly over its
  // life. These add white motion noise per metre travelled between scans to cover it:
  // var += (sigma * |translation|)² on x, y and heading. 0 = trust cov_planar as is.
  double extra_motion_sigma_rel = 0.0;           // translation std per metre travelled [m/m]
  double extra_motion_sigma_heading_per_m = 0.0;  // heading std per metre travelled [rad/m]
  double process_noise_m2_per_scan = 1e-6;  // extra isotropic random walk per scan [m²] (static landmarks: tiny)

  // --- Track management -------------------------------------------------------------------
  int confirm_m = 3;                  // confirm when M of the last N in-view scans were hits [-]
  int confirm_n = 5;                  // N of the M-of-N rule [-]
  int max_consecutive_misses = 5;     // delete a confirmed track after this many in-view misses [-]
  double initial_existence = 0.5;     // existence probability of a track born from one detection [-]
  double survival_prob = 0.999;       // per-scan probability that a landmark keeps existing [-]
  double delete_existence = 0.01;     // delete any track whose existence falls below this [-]
  double delete_range_m = 80.0;       // delete tracks farther than this from the vehicle [m]
  int max_tracks = 512;               // capacity (preallocated); births beyond it are counted and dropped [-]
  int max_detections = 256;           // detections used per scan; the rest are counted and dropped [-]
  int num_classes = 5;                // class ids accepted are 0 .. num_classes-1 (landmark_obs_t.CLASS_*) [-]
  double max_abs_coordinate_m = 1e4;  // detections or poses beyond this magnitude are garbage [m]

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    const double inf = std::numeric_limits<double>::infinity();
    const Range open_unit{0.0, 1.0, true, true};
    const Range finite_non_negative{0.0, inf, false, true};
    a->Visit("gate_chi2", &gate_chi2, "-", "Mahalanobis gate d^2 (chi-square 2 dof, 0.99)", Positive());
    a->VisitEnum("association", &association, AssociationChoices(), "assignment of gated detections to tracks");
    a->Visit("detection_prob", &detection_prob, "-", "P_D of a landmark inside the field of view", open_unit);
    a->Visit("clutter_density", &clutter_density, "1/m^2", "false detections per m^2 per scan", finite_non_negative);
    a->Visit("max_range_m", &max_range_m, "m", "tracks beyond this range are not expected to be seen", Positive());
    a->Visit("min_range_m", &min_range_m, "m", "... nor closer than this (sensor blind zone)", NonNegative());
    a->Visit("half_fov_rad", &half_fov_rad, "rad", "half field of view around the x axis (pi: all around)",
             Range{0.0, M_PI + 1e-12, true, false});
    a->Visit("default_meas_sigma_m", &default_meas_sigma_m, "m", "std of a detection whose covariance is not PD",
             Positive());
    a->Visit("min_meas_sigma_m", &min_meas_sigma_m, "m", "floor of a detection's std", Positive());
    a->Visit("use_motion_noise", &use_motion_noise, "-", "propagate the relative-motion covariance into tracks");
    a->Visit("extra_motion_sigma_rel", &extra_motion_sigma_rel, "m/m", "extra translation std per metre travelled",
             Range{0.0, 10.0, false, true});
    a->Visit("extra_motion_sigma_heading_per_m", &extra_motion_sigma_heading_per_m, "rad/m",
             "extra heading std per metre travelled", Range{0.0, 10.0, false, true});
    a->Visit("process_noise_m2_per_scan", &process_noise_m2_per_scan, "m^2", "isotropic random walk per scan",
             NonNegative());
    a->Visit("confirm_m", &confirm_m, "-", "confirm when M of the last N in-view scans were hits", AtLeast(1));
    a->Visit("confirm_n", &confirm_n, "-", "N of the M-of-N rule", Between(1, 31));
    a->Visit("max_consecutive_misses", &max_consecutive_misses, "-", "delete a confirmed track after this many misses",
             AtLeast(1));
    a->Visit("initial_existence", &initial_existence, "-", "existence probability of a newborn track", open_unit);
    a->Visit("survival_prob", &survival_prob, "-", "per-scan probability that a landmark keeps existing",
             Range{0.0, 1.0, true, false});
    a->Visit("delete_existence", &delete_existence, "-", "delete a track whose existence falls below this",
             NonNegative());
    a->Visit("delete_range_m", &delete_range_m, "m", "delete tracks farther than this from the vehicle", Positive());
    a->Visit("max_tracks", &max_tracks, "-", "track capacity (preallocated)", Between(1, 100000));
    a->Visit("max_detections", &max_detections, "-", "detections used per scan", Between(1, 100000));
    a->Visit("num_classes", &num_classes, "-", "class ids accepted are 0 .. num_classes-1", Between(1, 128));
    a->Visit("max_abs_coordinate_m", &max_abs_coordinate_m, "m", "detections or poses beyond this are garbage",
             Positive());
  }

  /// Ranges (Serialize) and the cross-field conditions; on failure a one-line reason naming the field.
  bool Validate(std::string* error) const;
};

}  // namespace maploc::landmarks
