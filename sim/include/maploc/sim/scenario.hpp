#pragma once
// Scenario generator: a real KITTI drive (ground-truth poses, RTK GPS, OSM extract in
// the layout of ../shared/data) -> an LCM log of simulated sensor messages (VO_DELTA, PLACE_MATCH,
// LANDMARK_OBS, GROUND_TRUTH, CONFIG), every message flagged `simulated`.
//
// Error model of the simulated VO (documented in the CONFIG message of every log):
//  - scale error e_s: Ornstein-Uhlenbeck over distance, stationary std trans_pct/100 * k_s (0.8),
//    correlation length 150 m; the increment is (1 + e_s) * true + white noise;
//  - heading-rate bias w: Ornstein-Uhlenbeck, std rot_deg_per_m * k_r (1.7), correlation 100 m;
//    dheading = true + w * l + white noise (0.02 deg / sqrt(m));
//  - white translation noise 0.01 m / sqrt(m) along and across;
//  - mono: increments divided by the true scale s(t) [m per VO unit], s(0) = mono_scale,
//    log s random walk mono_scale_drift_per_sqrt_m; ground_scale = s(t) (1 + N(0, 0.1^2)).
// The constants k_s, k_r were chosen so the KITTI segment metric of the generated VO (printed
// by the generator) is close to trans_pct and rot_deg_per_m: over 12 runs (seq 00/05/07/09,
// seeds 1-3) at 2.5 % / 0.01 deg/m the generated VO measured t_rel 2.9 % and r_rel 0.011 deg/m
// on average (single runs 1.3-5.8 %, 0.004-0.03 deg/m).
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/common/kitti.hpp"
#include "maploc/common/params.hpp"
#include "maploc/common/se2.hpp"
#include "maploc/map/features.hpp"

namespace maploc {
namespace map { class Map; }
namespace mcl {

/// A drive placed in the map frame.
struct Drive {
  std::string seq;
  std::string osm_path;
  std::vector<double> times_s;        // per frame [s]
  std::vector<kitti::Pose34> poses;   // KITTI ground truth (camera 0 of frame 0)
  std::vector<SE2> T_map_body;        // planar vehicle pose in the map frame
  std::vector<double> distance_m;     // cumulative path length
  // GT -> GPS fit (FitGtToGps): residual RMS / max with the lever arm, heading of the map frame,
  // and the RMS of the plain rigid fit for comparison [m, deg].
  double align_rms_m = 0, align_max_m = 0, align_heading_deg = 0, align_rigid_rms_m = 0;
  // GPS antenna (OXTS unit) relative to camera 0 in the vehicle plane: forward, left [m].
  Eigen::Vector2d gps_lever_arm = Eigen::Vector2d::Zero();
  bool times_from_file = false;
};

struct DrivePaths {
  std::string poses, times, gps, osm;
};
/// Paths of sequence `seq` in a directory laid out like ../shared/data.
DrivePaths DrivePathsFor(const std::string& data_dir, const std::string& seq);
/// How the ground truth is placed in the map: the KITTI poses (camera 0) p_i with heading phi_i
/// in frame 0's plane against the GPS fixes q_i of the same frames in the map frame, as
///   q_i = T_map_plane (p_i + R(phi_i) l),
/// l the GPS antenna's offset from camera 0 in the vehicle frame. A rigid fit without l leaves a
/// heading-dependent residual of ~1 m on a winding drive and places the camera's truth that far
/// from where the map (drawn in GPS coordinates) has it. With `lever_arm` given, l is that and
/// only T_map_plane is fitted; with nullptr, l is fitted too when the headings spread (1 - |mean
/// heading vector| >= kLeverArmMinHeadingSpread: on a straight drive l is a constant offset the
/// translation takes up, and stays 0).
struct GpsFit {
  SE2 T_map_plane;
  Eigen::Vector2d lever_arm = Eigen::Vector2d::Zero();
  double rms_m = 0, max_m = 0, rigid_rms_m = 0;
};
constexpr double kLeverArmMinHeadingSpread = 0.05;
GpsFit FitGtToGps(const std::vector<Eigen::Vector2d>& p, const std::vector<double>& phi,
                  const std::vector<Eigen::Vector2d>& q, const Eigen::Vector2d* lever_arm = nullptr);

/// The KITTI car's OXTS GPS/IMU relative to camera 0, forward and left [m], from the raw data's
/// calibration (calib_imu_to_velo: the unit 0.81 m behind and 0.32 m left of the Velodyne;
/// calib_velo_to_cam: the Velodyne 0.27 m behind camera 0). LoadDrive places every drive with it.
inline const Eigen::Vector2d kKittiGpsLeverArm(-1.08, 0.32);

/// Reads the drive and places its ground truth in the map frame (FitGtToGps with
/// kKittiGpsLeverArm). Throws maploc::Error naming the missing / malformed file.
Drive LoadDrive(const std::string& data_dir, const std::string& seq, const map::Map& map);

/// Planar (x forward, y left, heading) pose of a KITTI camera pose in frame 0's plane.
SE2 PlanarFromKitti(const kitti::Pose34& p);

struct ScenarioParams {
  bool mono = false;
  double trans_pct = 2.5;          // VO translation error target [%]
  double rot_deg_per_m = 0.01;     // VO rotation error target [deg/m]
  double mono_scale = 0.5;         // true metres per mono VO unit at the start [m/unit]
  double mono_scale_drift_per_sqrt_m = 0.002;  // [1/sqrt(m)]
  double ground_scale_rel_std = 0.1;           // noise of the ground-plane scale hint [-]
  std::string odometry_path;       // real trajectory (KITTI pose format) instead of the model
  /// Pose i of the odometry file is the pose of frame i + this (frames before the first pose hold
  /// it, the file's last poses past the drive are unused). A file written by a tracker that started
  /// a frame late: KITTI_00_SPTAM.txt's steps match the ground truth's one frame later (its
  /// per-frame step lengths differ from the ground truth's by 0.011 m on average at +1, 0.015 m at
  /// 0; ORB-SLAM's file: 0.011 m at 0) [frames].
  int odometry_frame_offset = 0;
  double pr_rate_hz = 1.0;         // place matches per second [Hz]
  double pr_alias = 0.1;           // probability of an aliased (wrong) match [-]
  double pr_db_spacing_m = 5.0;    // database node spacing along the drive [m]
  double pr_db_noise_m = 1.0;      // DGPS error of the database nodes [m]
  double pr_alias_min_m = 50.0;    // an aliased node is at least this far from the truth [m]
  /// > 0: aliasing comes in bursts: an aliased match starts a burst during which every match is
  /// the same wrong node, a look-alike place (heading within 30 deg of the vehicle's when the
  /// database has one), for this long; bursts start so that pr_alias stays the aliased fraction.
  /// 0: each match is aliased independently [s].
  double pr_alias_burst_s = 0.0;
  double on_road_max_m = 8.0;      // node is on-road if its road distance <= this [m]
  double lm_range_m = 30.0;        // landmark detection range [m]
  double lm_noise_m = 0.3;         // landmark position noise [m]
  double lm_miss = 0.2;            // miss probability [-]
  double lm_clutter = 0.3;         // clutter detections per scan (Poisson mean) [-]
  /// Feature CSV (map::ReadFeatureCsv format, simulated or surveyed). When set, LANDMARK_OBS
  /// come from these features INSTEAD of the extract's OSM point features, and the pathmap
  /// filter of `maploc eval` loads the same CSV as its map features. "" = OSM point features.
  std::string features_csv;
  bool features_simulated = false;  // the CSV declares itself simulated (set by LoadScenarioFeatures)
  /// CSV features only: the simulated world's landmark i lies at csv_i + e_i, e_i ~ N(0, k^2 C_i)
  /// drawn once per feature (C_i the CSV's declared covariance), so the map is as accurate as it
  /// claims, not exact. 0 = the CSV positions are the truth [-].
  double feature_map_error_scale = 1.0;
  /// GNSS (channel GNSS, gnss_fix_t): fixes at gnss_rate_hz (0: none) drawn around the truth
  /// with gnss_sigma_m per axis plus a constant bias of gnss_bias_m in a direction drawn once per
  /// drive (the reported covariance says sigma only, as a receiver would), none inside the
  /// outages: pairs start,length [s from the drive's start]. Its own random stream: switching
  /// GNSS on leaves every other message of the scenario unchanged.
  double gnss_rate_hz = 0.0;
  double gnss_sigma_m = 3.0;
  double gnss_bias_m = 0.0;
  std::vector<double> gnss_outages;
  /// Seed of that map-error draw, i.e. of the simulated world; 0 = derived from `seed`. Two
  /// drives through one world (map enrichment: the second drive sees the landmarks the first
  /// one mapped) share it and differ in `seed` [-].
  uint64_t map_error_seed = 0;
  double kidnap_at_s = -1.0;       // >= 0: ground truth jumps kidnap_m at this time [s]
  double kidnap_m = 500.0;         // [m]
  int max_frames = 0;              // 0 = whole drive
  uint64_t seed = 1;
  std::string Describe() const;    // YAML, for the CONFIG message

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("mono", &mono, "-", "monocular VO (unknown scale) instead of stereo");
    a->Visit("trans_pct", &trans_pct, "%", "VO translation error target", NonNegative());
    a->Visit("rot_deg_per_m", &rot_deg_per_m, "deg/m", "VO rotation error target", NonNegative());
    a->Visit("mono_scale", &mono_scale, "m/unit", "true metres per mono VO unit at the start", Positive());
    a->Visit("mono_scale_drift_per_sqrt_m", &mono_scale_drift_per_sqrt_m, "1/sqrt(m)", "mono scale random walk", NonNegative());
    a->Visit("ground_scale_rel_std", &ground_scale_rel_std, "-", "noise of the ground-plane scale hint", NonNegative());
    a->Visit("odometry_path", &odometry_path, "", "real trajectory (KITTI pose format) instead of the model");
    a->Visit("odometry_frame_offset", &odometry_frame_offset, "frames", "pose i of the odometry file is frame i + this",
             Between(-100, 100));
    a->Visit("pr_rate_hz", &pr_rate_hz, "Hz", "place matches per second", NonNegative());
    a->Visit("pr_alias", &pr_alias, "-", "probability of an aliased (wrong) match", Fraction());
    a->Visit("pr_db_spacing_m", &pr_db_spacing_m, "m", "database node spacing along the drive", Positive());
    a->Visit("pr_db_noise_m", &pr_db_noise_m, "m", "DGPS error of the database nodes", NonNegative());
    a->Visit("pr_alias_min_m", &pr_alias_min_m, "m", "an aliased node is at least this far from the truth", NonNegative());
    a->Visit("pr_alias_burst_s", &pr_alias_burst_s, "s",
             "> 0: aliased matches come in bursts of this length, the same look-alike place; 0 = independent",
             NonNegative());
    a->Visit("on_road_max_m", &on_road_max_m, "m", "a node is on-road if its road distance <= this", NonNegative());
    a->Visit("lm_range_m", &lm_range_m, "m", "landmark detection range", NonNegative());
    a->Visit("lm_noise_m", &lm_noise_m, "m", "landmark position noise", NonNegative());
    a->Visit("lm_miss", &lm_miss, "-", "landmark miss probability", Fraction());
    a->Visit("lm_clutter", &lm_clutter, "-", "clutter detections per scan (Poisson mean)", NonNegative());
    a->Visit("features_csv", &features_csv, "", "landmarks from this feature CSV instead of the OSM point features");
    a->Visit("feature_map_error_scale", &feature_map_error_scale, "-", "world = CSV + one draw of k^2 C_i (0 = exact)",
             NonNegative());
    a->Visit("gnss_rate_hz", &gnss_rate_hz, "Hz", "GNSS fixes per second (0 = none)", NonNegative());
    a->Visit("gnss_sigma_m", &gnss_sigma_m, "m", "GNSS noise per axis (also the reported sigma)", NonNegative());
    a->Visit("gnss_bias_m", &gnss_bias_m, "m", "constant GNSS bias, direction drawn once (not reported)", NonNegative());
    a->Visit("gnss_outages", &gnss_outages, "s", "no GNSS in these stretches: start,length pairs from the drive's start");
    a->Visit("map_error_seed", &map_error_seed, "-", "seed of the world's map-error draw (0 = from seed)");
    a->Visit("kidnap_at_s", &kidnap_at_s, "s", ">= 0: ground truth jumps kidnap_m at this time");
    a->Visit("kidnap_m", &kidnap_m, "m", "length of the kidnapping jump", NonNegative());
    a->Visit("max_frames", &max_frames, "-", "0 = whole drive", NonNegative());
    a->Visit("seed", &seed, "-", "random generator seed");
  }
};

/// The features LANDMARK_OBS are generated from: the CSV of params.features_csv when set (and
/// params->features_simulated from its "# simulated" line), else the map's OSM point features.
/// Throws maploc::Error naming the file on a malformed CSV.
map::FeatureIndex LoadScenarioFeatures(const map::Map& map, ScenarioParams* params);

/// What the generator did (for the table it prints).
struct ScenarioSummary {
  int frames = 0, vo_msgs = 0, place_msgs = 0, place_aliased = 0, landmark_msgs = 0,
      landmark_dets = 0, gt_msgs = 0, gnss_msgs = 0;
  int kidnap_frame = -1;           // scenario step at which the jump happened
  double kidnap_jump_m = 0;
  double vo_t_rel_pct = 0, vo_r_rel_deg_per_m = 0;  // KITTI segment metric of the VO
  double length_m = 0;
};

/// Writes the log (LANDMARK_OBS from LoadScenarioFeatures). Throws maploc::Error when the output cannot be written.
ScenarioSummary GenerateScenario(const Drive& drive, const map::Map& map,
                                 const ScenarioParams& params, const std::string& log_path);

}  // namespace mcl
}  // namespace maploc
