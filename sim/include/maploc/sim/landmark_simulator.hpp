#pragma once
// Generator of landmark scans with known truth, for the tracker's tests and benchmark:
// static landmarks in a corridor along a gently curving vehicle path, detections with
// probability P_D inside the field of view, range-dependent anisotropic Gaussian noise with the
// true covariance reported, Poisson clutter uniform over the field of view, and noisy planar
// odometry (the vehicle pose the tracker sees is the integrated noisy motion).
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/se2.hpp"
#include "maploc/landmarks/tracker.hpp"

namespace maploc::landmarks {

struct SimParams {
  uint32_t seed = 1;
  int num_landmarks = 60;             // placed uniformly in the corridor [-]
  double corridor_length_m = 300.0;   // along the path [m]
  double corridor_min_offset_m = 3.0;  // lateral offset range of the landmarks, both sides [m]
  double corridor_max_offset_m = 20.0;
  double speed_mps = 5.0;             // vehicle speed [m/s]
  double yaw_rate_amplitude_rps = 0.05;  // yaw rate = A sin(2 pi t / period) [rad/s]
  double yaw_rate_period_s = 30.0;
  double scan_period_s = 0.1;         // one scan (and one odometry step) per period [s]
  double detection_prob = 0.9;        // [-]
  double clutter_density = 0.002;     // clutter per m² of field of view per scan [1/m²]
  double max_range_m = 30.0;          // field of view (same shape as TrackerParams) [m]
  double min_range_m = 0.5;
  double half_fov_rad = 3.14159265358979323846;
  double sigma_range_m = 0.10;        // measurement std along the line of sight at 0 m [m]
  double sigma_range_per_m = 0.005;   // ... growing with range [m/m]
  double sigma_bearing_rad = 0.005;   // cross-range std = range * sigma_bearing (+ sigma_range_m floor)
  double odo_sigma_xy_m = 0.0;        // odometry std per step (each of dx, dy) [m]
  double odo_sigma_heading_rad = 0.0; // odometry heading std per step [rad]
  double odo_scale_bias = 0.0;        // constant odometry scale error, NOT in cov_rel [-]
  int num_classes = 5;                // classes 1 .. num_classes-1 used for landmarks and clutter
  double width_sigma_m = 0.05;        // noise of the reported width [m]
};

struct SimScan {
  ObservationSet obs;
  MotionInput motion;
  std::vector<int> origin;  // per detection: landmark index, or -1 for clutter
  SE2 T_world_body;         // true vehicle pose
};

class Simulator {
 public:
  explicit Simulator(const SimParams& params);

  /// Advances one scan period (the first call returns the scan at the start pose).
  const SimScan& Next();

  int num_landmarks() const { return static_cast<int>(landmarks_world_.size()); }
  const Eigen::Vector2d& LandmarkWorld(int k) const { return landmarks_world_[k]; }
  int LandmarkClass(int k) const { return classes_[k]; }
  double LandmarkWidth(int k) const { return widths_[k]; }
  /// Where landmark k truly is in the (drifting) odometry frame at the current scan:
  /// T_odom_body * T_world_body^-1 * p_world.
  Eigen::Vector2d LandmarkInOdom(int k) const;
  /// Whether landmark k is inside the field of view at the current scan (truth).
  bool LandmarkInView(int k) const;
  /// Stops detecting landmark k from the next scan on (it was removed from the world).
  void Remove(int k) { alive_[k] = 0; }
  /// Adds a landmark at a world position (for hand-made scenes).
  int AddLandmark(const Eigen::Vector2d& p_world, int class_id, double width_m);
  const SimParams& params() const { return params_; }
  double FovAreaM2() const;

 private:
  Eigen::Matrix2d MeasurementCov(const Eigen::Vector2d& q_body) const;
  Detection MakeDetection(const Eigen::Vector2d& q_body, int class_id, double width_m);

  SimParams params_;
  std::mt19937 rng_;
  std::vector<Eigen::Vector2d> landmarks_world_;
  std::vector<int> classes_;
  std::vector<double> widths_;
  std::vector<char> alive_;
  SE2 T_world_body_, T_odom_body_;
  double t_s_ = 0.0;
  bool started_ = false;
  SimScan scan_;
};

}  // namespace maploc::landmarks
