#include "maploc/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <random>
#include <sstream>

#include <Eigen/Cholesky>

#include <fmt/format.h>
#include <lcm/lcm-cpp.hpp>

#include "maploc/common/error.hpp"
#include "maploc/config_t.hpp"
#include "maploc/eval/trajectory.hpp"
#include "maploc/gnss_fix_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/landmark_obs_t.hpp"
#include "maploc/map/map.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/vo_delta_t.hpp"
#include "maploc/sim/sim_features.hpp"

namespace maploc::mcl {

namespace fs = std::filesystem;

DrivePaths DrivePathsFor(const std::string& dir, const std::string& seq) {
  DrivePaths p;
  p.poses = dir + "/kitti_odometry_ground_truth/poses/" + seq + ".txt";
  p.times = dir + "/kitti_odometry_ground_truth/times/" + seq + ".txt";
  p.gps = dir + "/kitti_gps_osm_karlsruhe/gps_per_odometry_frame/" + seq + ".csv";
  p.osm = dir + "/kitti_gps_osm_karlsruhe/osm/kitti_" + seq + ".osm";
  return p;
}

SE2 PlanarFromKitti(const kitti::Pose34& p) {
  // KITTI camera: x right, y down, z forward. Plane: forward = z, left = -x.
  return SE2(p(2, 3), -p(0, 3), std::atan2(-p(0, 2), p(2, 2)));
}

namespace {

// Least-squares 2-D rigid transform taking the points a onto b (Procrustes).
SE2 Procrustes(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  Eigen::Vector2d am = Eigen::Vector2d::Zero(), bm = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < a.size(); ++i) { am += a[i]; bm += b[i]; }
  am /= static_cast<double>(a.size());
  bm /= static_cast<double>(b.size());
  double sc = 0, ss = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector2d u = a[i] - am, v = b[i] - bm;
    sc += u.x() * v.x() + u.y() * v.y();
    ss += u.x() * v.y() - u.y() * v.x();
  }
  const double th = std::atan2(ss, sc);
  const Eigen::Vector2d t = bm - SE2(0, 0, th) * am;
  return SE2(t.x(), t.y(), th);
}

Eigen::Vector2d Rotate(double a, const Eigen::Vector2d& v) {
  return Eigen::Vector2d(std::cos(a) * v.x() - std::sin(a) * v.y(), std::sin(a) * v.x() + std::cos(a) * v.y());
}

}  // namespace

GpsFit FitGtToGps(const std::vector<Eigen::Vector2d>& p, const std::vector<double>& phi,
                  const std::vector<Eigen::Vector2d>& q, const Eigen::Vector2d* lever_arm) {
  const size_t n = p.size();
  std::vector<Eigen::Vector2d> pl(n);
  // The rigid fit of the antenna's positions for lever arm l, and its residuals.
  auto fit_with = [&](const Eigen::Vector2d& l) {
    for (size_t i = 0; i < n; ++i) pl[i] = p[i] + Rotate(phi[i], l);
    return Procrustes(pl, q);
  };
  auto residuals = [&](const SE2& T, double* rms, double* mx) {
    double sum2 = 0;
    *mx = 0;
    for (size_t i = 0; i < n; ++i) {
      const double e = (T * pl[i] - q[i]).norm();
      sum2 += e * e;
      *mx = std::max(*mx, e);
    }
    *rms = std::sqrt(sum2 / static_cast<double>(n));
  };
  GpsFit f;
  double rigid_max = 0;
  residuals(fit_with(Eigen::Vector2d::Zero()), &f.rigid_rms_m, &rigid_max);
  Eigen::Vector2d l = Eigen::Vector2d::Zero();
  // The lever arm is observable only when the heading varies: with one heading it is a constant
  // offset the translation absorbs. Spread = 1 - |mean heading vector| (0 for a straight drive).
  Eigen::Vector2d hm = Eigen::Vector2d::Zero();
  for (double a : phi) hm += Eigen::Vector2d(std::cos(a), std::sin(a));
  if (lever_arm) {
    l = *lever_arm;
  } else if (1.0 - hm.norm() / static_cast<double>(n) >= kLeverArmMinHeadingSpread) {
    // Alternate: the rigid fit for the current arm, then the arm as the mean of the residuals
    // rotated into the vehicle frame (its least-squares value for that fit).
    for (int it = 0; it < 100; ++it) {
      const SE2 inv = fit_with(l).Inverse();
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      for (size_t i = 0; i < n; ++i) sum += Rotate(-phi[i], inv * q[i] - p[i]);
      const Eigen::Vector2d next = sum / static_cast<double>(n);
      const double step = (next - l).norm();
      l = next;
      if (step < 1e-6) break;
    }
  }
  f.lever_arm = l;
  f.T_map_plane = fit_with(l);
  residuals(f.T_map_plane, &f.rms_m, &f.max_m);
  return f;
}

Drive LoadDrive(const std::string& data_dir, const std::string& seq, const map::Map& map) {
  const DrivePaths paths = DrivePathsFor(data_dir, seq);
  if (!fs::exists(data_dir))
    throw Error("data directory " + data_dir + " does not exist (expected the layout of ../shared/data; pass --data DIR)");
  for (const auto& f : {paths.poses, paths.gps})
    if (!fs::exists(f)) throw Error(f + ": file not found (sequence " + seq + " in " + data_dir + ")");
  Drive d;
  d.seq = seq;
  d.osm_path = paths.osm;
  d.poses = kitti::ReadPoses(paths.poses);
  if (d.poses.size() < 2) throw Error(paths.poses + ": fewer than 2 poses");
  if (fs::exists(paths.times)) {
    d.times_s = kitti::ReadTimes(paths.times);
    d.times_from_file = true;
    if (d.times_s.size() != d.poses.size())
      throw Error(fmt::format("{}: {} times but {} poses in {}", paths.times, d.times_s.size(), d.poses.size(), paths.poses));
  } else {
    d.times_s.resize(d.poses.size());
    for (size_t i = 0; i < d.poses.size(); ++i) d.times_s[i] = 0.1 * i;  // 10 Hz
  }
  const std::vector<kitti::GpsRow> gps = kitti::ReadGpsCsv(paths.gps);
  std::vector<Eigen::Vector2d> p, q;
  std::vector<double> phi;
  for (const auto& g : gps) {
    if (g.frame < 0 || g.frame >= static_cast<int>(d.poses.size())) continue;
    const SE2 s = PlanarFromKitti(d.poses[g.frame]);
    p.push_back(s.translation());
    phi.push_back(s.theta);
    q.push_back(map.projection().Forward({g.lat_deg, g.lon_deg}));
  }
  if (p.size() < 2) throw Error(paths.gps + ": fewer than 2 rows match the frames of " + paths.poses);
  const GpsFit fit = FitGtToGps(p, phi, q, &kKittiGpsLeverArm);
  const SE2 T_map_plane = fit.T_map_plane;
  d.gps_lever_arm = fit.lever_arm;
  d.align_rms_m = fit.rms_m;
  d.align_max_m = fit.max_m;
  d.align_rigid_rms_m = fit.rigid_rms_m;
  d.align_heading_deg = T_map_plane.theta * 180.0 / M_PI;
  double dist = 0;
  for (size_t i = 0; i < d.poses.size(); ++i) {
    d.T_map_body.push_back(T_map_plane * PlanarFromKitti(d.poses[i]));
    if (i > 0) dist += (d.T_map_body[i].translation() - d.T_map_body[i - 1].translation()).norm();
    d.distance_m.push_back(dist);
  }
  return d;
}

std::string ScenarioParams::Describe() const {
  std::ostringstream o;
  o << "scenario:\n  vo: " << (mono ? "mono" : "stereo") << "\n  trans_pct: " << trans_pct
    << "\n  rot_deg_per_m: " << rot_deg_per_m << "\n  mono_scale: " << mono_scale
    << "\n  mono_scale_drift_per_sqrt_m: " << mono_scale_drift_per_sqrt_m
    << "\n  ground_scale_rel_std: " << ground_scale_rel_std << "\n  odometry: '" << odometry_path
    << "'\n  pr_rate_hz: " << pr_rate_hz << "\n  pr_alias: " << pr_alias
    << "\n  pr_db_spacing_m: " << pr_db_spacing_m << "\n  pr_db_noise_m: " << pr_db_noise_m
    << "\n  pr_alias_min_m: " << pr_alias_min_m;
  if (pr_alias_burst_s > 0) o << "\n  pr_alias_burst_s: " << pr_alias_burst_s;
  if (odometry_frame_offset != 0) o << "\n  odometry_frame_offset: " << odometry_frame_offset;
  o << "\n  on_road_max_m: " << on_road_max_m
    << "\n  lm_range_m: " << lm_range_m << "\n  lm_noise_m: " << lm_noise_m
    << "\n  lm_miss: " << lm_miss << "\n  lm_clutter: " << lm_clutter
    << "\n  features_csv: '" << features_csv << "'\n  features_source: "
    << (features_csv.empty() ? "osm" : (features_simulated ? "csv_simulated" : "csv_surveyed"))
    << "\n  features_simulated: " << (features_simulated ? "true" : "false")
    << "\n  feature_map_error_scale: " << (features_csv.empty() ? 0.0 : feature_map_error_scale)
    << "\n  map_error_seed: " << (map_error_seed != 0 ? map_error_seed : seed);
  if (gnss_rate_hz > 0) {
    o << "\n  gnss_rate_hz: " << gnss_rate_hz << "\n  gnss_sigma_m: " << gnss_sigma_m << "\n  gnss_bias_m: " << gnss_bias_m
      << "\n  gnss_outages: [";
    for (size_t i = 0; i < gnss_outages.size(); ++i) o << (i ? ", " : "") << gnss_outages[i];
    o << "]";
  }
  o << "\n  kidnap_at_s: " << kidnap_at_s << "\n  kidnap_m: " << kidnap_m
    << "\n  max_frames: " << max_frames << "\n  seed: " << seed
    << "\n  error_model: 'OU scale error (std trans_pct/100*0.8, 150 m), OU heading-rate bias (std "
       "rot_deg_per_m*1.7, 100 m), white 0.01 m/sqrt(m), 0.02 deg/sqrt(m)'\n";
  return o.str();
}

namespace {

constexpr int64_t kEpochUs = 1317600000000000LL;  // 2011-10-03, the KITTI recording days

template <typename Msg>
void Write(lcm::LogFile& log, const std::string& channel, const Msg& msg, int64_t utime) {
  std::vector<uint8_t> buf(msg.getEncodedSize());
  msg.encode(buf.data(), 0, static_cast<int>(buf.size()));
  lcm::LogEvent ev;
  ev.eventnum = 0;
  ev.timestamp = utime;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(buf.size());
  ev.data = buf.data();
  if (log.writeEvent(&ev) != 0) throw Error("cannot write event " + channel + " to the log");
}

int8_t ClassOfKind(const std::string& kind) {
  if (kind.find("street_lamp") != std::string::npos || kind.find("street_light") != std::string::npos)
    return landmark_obs_t::CLASS_POLE;
  if (kind.find("traffic_signals") != std::string::npos) return landmark_obs_t::CLASS_TRAFFIC_LIGHT;
  if (kind.find("traffic_sign") != std::string::npos || kind.find("bus_stop") != std::string::npos)
    return landmark_obs_t::CLASS_SIGN;
  if (kind.find("tree") != std::string::npos) return landmark_obs_t::CLASS_TREE;
  return landmark_obs_t::CLASS_UNKNOWN;
}

}  // namespace

map::FeatureIndex LoadScenarioFeatures(const map::Map& map, ScenarioParams* prm) {
  if (prm->features_csv.empty()) {
    prm->features_simulated = false;
    return map.features();
  }
  if (!fs::exists(prm->features_csv)) throw Error(prm->features_csv + ": feature CSV not found (--features)");
  prm->features_simulated = FeatureCsvIsSimulated(prm->features_csv);
  return map::FeatureIndex(map::ReadFeatureCsv(prm->features_csv, map.projection(), map.params().osm.feature_sigma_m));
}

namespace {

struct DbNode {
  Eigen::Vector2d p;
  double heading;
  bool on_road;
};

// Where the simulated world's landmarks really are: the CSV's positions plus a map error drawn
// from each feature's declared covariance (own generator: the other streams stay unchanged).
std::vector<Eigen::Vector2d> FeatureTruth(const map::FeatureIndex& features, const ScenarioParams& prm) {
  std::vector<Eigen::Vector2d> feature_truth;
  std::mt19937_64 frng((prm.map_error_seed != 0 ? prm.map_error_seed : prm.seed) ^ 0x9e3779b97f4a7c15ull);
  std::normal_distribution<double> fn(0.0, 1.0);
  const double k = prm.features_csv.empty() ? 0.0 : prm.feature_map_error_scale;
  for (const auto& ft : features.features()) {
    Eigen::Vector2d e = Eigen::Vector2d::Zero();
    if (k > 0.0) {
      const Eigen::Matrix2d L = ft.cov_m2.llt().matrixL();
      const double a = fn(frng), b = fn(frng);
      e = k * (L * Eigen::Vector2d(a, b));
    }
    feature_truth.push_back(ft.p_map + e);
  }
  return feature_truth;
}

// The frame order, with an optional kidnapping: jump to the frame ~kidnap_m away.
std::vector<int> FrameOrder(const Drive& drive, const ScenarioParams& prm, ScenarioSummary* sum) {
  std::vector<int> frames;
  const int n_all = static_cast<int>(drive.T_map_body.size());
  for (int i = 0; i < n_all; ++i) {
    if (prm.kidnap_at_s >= 0 && drive.times_s[i] >= prm.kidnap_at_s) {
      int best = -1;
      double best_e = 1e18;
      for (int j = 0; j + 300 < n_all; ++j) {  // leave >= 30 s of driving after the jump
        const double e = std::abs((drive.T_map_body[j].translation() - drive.T_map_body[i].translation()).norm() - prm.kidnap_m);
        if (e < best_e) { best_e = e; best = j; }
      }
      if (best < 0) throw Error("kidnapping: the drive has no frame about " + std::to_string(prm.kidnap_m) + " m away");
      sum->kidnap_frame = static_cast<int>(frames.size());
      sum->kidnap_jump_m = (drive.T_map_body[best].translation() - drive.T_map_body[i].translation()).norm();
      for (int j = best; j < n_all; ++j) frames.push_back(j);
      break;
    }
    frames.push_back(i);
  }
  if (prm.max_frames > 0 && static_cast<int>(frames.size()) > prm.max_frames) frames.resize(prm.max_frames);
  return frames;
}

// The real odometry trajectory (instead of the error model), empty when none is given.
std::vector<SE2> RealOdometry(const Drive& drive, const ScenarioParams& prm) {
  std::vector<SE2> real_odo;
  if (prm.odometry_path.empty()) return real_odo;
  const auto poses = kitti::ReadPoses(prm.odometry_path);
  if (poses.size() != drive.poses.size())
    throw Error(fmt::format("{}: {} poses, expected {} (one per frame of sequence {})", prm.odometry_path,
                            poses.size(), drive.poses.size(), drive.seq));
  const int n = static_cast<int>(poses.size());
  for (int k = 0; k < n; ++k) {
    const int i = std::clamp(k - prm.odometry_frame_offset, 0, n - 1);
    real_odo.push_back(PlanarFromKitti(poses[static_cast<size_t>(i)]));
  }
  return real_odo;
}

// One pass over the frames, writing the messages of each; the random streams are drawn in the
// order of the frames and, within a frame, place match, landmarks, VO.
class ScenarioWriter {
 public:
  ScenarioWriter(const Drive& drive, const map::Map& map, const ScenarioParams& prm, const std::string& log_path)
      : drive_(drive), map_(map), prm_(prm), features_(LoadScenarioFeatures(map, &prm_)),
        feature_truth_(FeatureTruth(features_, prm_)), rng_(prm_.seed), log_path_(log_path),
        gnss_rng_(prm_.seed ^ 0x9e3779b97f4a7c15ULL) {
    if (prm_.gnss_outages.size() % 2 != 0)
      throw Error("scenario: gnss_outages: expected start,length pairs, got an odd count (" +
                  std::to_string(prm_.gnss_outages.size()) + ")");
    const double a = 2.0 * M_PI * gnss_u01_(gnss_rng_);
    gnss_bias_ = prm_.gnss_bias_m * Eigen::Vector2d(std::cos(a), std::sin(a));
  }

  ScenarioSummary Run();

 private:
  void OpenLog() {
    fs::path out(log_path_);
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    log_ = std::make_unique<lcm::LogFile>(log_path_, "w");
    if (!log_->good()) throw Error(log_path_ + ": cannot open the log for writing");
  }
  void BuildDatabase();
  void WriteConfig();
  void WriteGroundTruth(int f, const SE2& T, int64_t utime);
  void WritePlaceMatch(const SE2& T, int64_t utime);
  int AliasedNode(const SE2& T);
  int BurstNode(const SE2& T, int64_t utime);
  void WriteLandmarks(const SE2& T, int64_t utime);
  void WriteGnss(const SE2& T, double t_s, int64_t utime);
  void WriteVo(size_t k, int64_t utime);

  const Drive& drive_;
  const map::Map& map_;
  ScenarioParams prm_;
  const map::FeatureIndex features_;
  const std::vector<Eigen::Vector2d> feature_truth_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> n01_{0.0, 1.0};
  std::uniform_real_distribution<double> u01_{0.0, 1.0};
  std::string log_path_;
  std::unique_ptr<lcm::LogFile> log_;
  ScenarioSummary sum_;
  std::vector<int> frames_;
  std::vector<SE2> real_odo_;
  std::vector<DbNode> db_;
  // Error-model state (see the header: ks, kr calibrated against the KITTI metric).
  static constexpr double kS = 0.8, kR = 1.7;
  double e_s_ = 0, w_bias_ = 0, log_s_ = 0;
  SE2 odom_;         // integrated (noisy) VO in the odometry frame [m or units]
  SE2 odom_metric_;  // the same in metres (for the segment metric)
  double odom_dist_ = 0;
  std::vector<SE2> gt_seq_, vo_seq_;
  int seq_vo_ = 0, seq_pr_ = 0, seq_lm_ = 0, seq_gt_ = 0;
  double next_pr_s_ = 0.5;
  std::mt19937_64 gnss_rng_;      // GNSS noise: a stream of its own (the others do not move)
  std::normal_distribution<double> gnss_n01_{0.0, 1.0};  // own objects: a normal caches draws
  std::uniform_real_distribution<double> gnss_u01_{0.0, 1.0};
  Eigen::Vector2d gnss_bias_ = Eigen::Vector2d::Zero();
  double next_gnss_s_ = 0.0;
  int seq_gnss_ = 0;
  int burst_node_ = -1;          // the look-alike node of the current aliasing burst (-1: none)
  int64_t burst_end_utime_ = 0;  // the burst lasts until this capture time
  int64_t prev_vo_utime_ = -1;  // capture time of the previous VO_DELTA's frame
};

// The place database along the drive.
void ScenarioWriter::BuildDatabase() {
  double last_d = -1e9;
  const int n_all = static_cast<int>(drive_.T_map_body.size());
  for (int i = 0; i < n_all; ++i) {
    if (drive_.distance_m[i] - last_d < prm_.pr_db_spacing_m) continue;
    last_d = drive_.distance_m[i];
    DbNode nd;
    nd.p = drive_.T_map_body[i].translation() + prm_.pr_db_noise_m * Eigen::Vector2d(n01_(rng_), n01_(rng_));
    nd.heading = drive_.T_map_body[i].theta;
    nd.on_road = map_.distance().Distance(nd.p.x(), nd.p.y()) <= prm_.on_road_max_m;
    db_.push_back(nd);
  }
}

void ScenarioWriter::WriteConfig() {
  config_t cfg;
  cfg.utime = kEpochUs;
  cfg.seq = 0;
  cfg.source_file = drive_.osm_path;
  cfg.yaml = prm_.Describe() + fmt::format("  drive: {}\n  align_rms_m: {:.3f}\n  align_rigid_rms_m: {:.3f}\n"
                                           "  gps_lever_arm_m: [{:.3f}, {:.3f}]\n",
                                           drive_.seq, drive_.align_rms_m, drive_.align_rigid_rms_m,
                                           drive_.gps_lever_arm.x(), drive_.gps_lever_arm.y());
  cfg.version = "maploc scenario 1";
  Write(*log_, "CONFIG", cfg, cfg.utime);
}

void ScenarioWriter::WriteGroundTruth(int f, const SE2& T, int64_t utime) {
  ground_truth_t gt;
  gt.utime = utime;
  gt.seq = seq_gt_++;
  gt.simulated = true;
  gt.frame_index = f;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) gt.t_world_cam[r * 4 + c] = drive_.poses[f](r, c);
  gt.x = T.x;
  gt.y = T.y;
  gt.heading_rad = T.theta;
  gt.has_map_pose = true;
  Write(*log_, "GROUND_TRUTH", gt, utime);
  ++sum_.gt_msgs;
}

// A random database node at least pr_alias_min_m from the truth; -1 when 100 draws found none.
int ScenarioWriter::AliasedNode(const SE2& T) {
  for (int tries = 0; tries < 100; ++tries) {
    const int j = static_cast<int>(u01_(rng_) * db_.size()) % static_cast<int>(db_.size());
    if ((db_[j].p - T.translation()).norm() >= prm_.pr_alias_min_m) return j;
  }
  return -1;
}

// Aliasing in bursts: inside a burst the same look-alike node; outside, a burst starts with the
// probability q that makes the aliased fraction pr_alias: with n matches per burst and bursts
// starting on a non-burst match with probability q, the fraction is q n / (q n + 1 - q) = a for
// q = a / (n (1 - a) + a).
int ScenarioWriter::BurstNode(const SE2& T, int64_t utime) {
  if (burst_node_ >= 0 && utime < burst_end_utime_) return burst_node_;
  burst_node_ = -1;
  const double a = prm_.pr_alias;
  const double n = std::max(1.0, prm_.pr_alias_burst_s * prm_.pr_rate_hz);
  const double q = a >= 1.0 ? 1.0 : a / (n * (1.0 - a) + a);
  if (u01_(rng_) >= q) return -1;
  // A look-alike place: far from the truth, on a road running the same way (within 30 deg),
  // when the database has one; else any far node.
  int far = -1;
  for (int tries = 0; tries < 200; ++tries) {
    const int j = static_cast<int>(u01_(rng_) * db_.size()) % static_cast<int>(db_.size());
    if ((db_[j].p - T.translation()).norm() < prm_.pr_alias_min_m) continue;
    if (far < 0) far = j;
    if (std::abs(WrapAngle(db_[j].heading - T.theta)) <= 30.0 * M_PI / 180.0) { far = j; break; }
  }
  if (far < 0) return -1;
  burst_node_ = far;
  burst_end_utime_ = utime + static_cast<int64_t>(std::llround(prm_.pr_alias_burst_s * 1e6));
  return burst_node_;
}

// PLACE_MATCH: the database node nearest the truth, or an aliased one far from it.
void ScenarioWriter::WritePlaceMatch(const SE2& T, int64_t utime) {
  int best = 0;
  double bd = 1e18;
  for (size_t j = 0; j < db_.size(); ++j) {
    const double d = (db_[j].p - T.translation()).squaredNorm();
    if (d < bd) { bd = d; best = static_cast<int>(j); }
  }
  bool aliased = false;
  if (prm_.pr_alias_burst_s > 0) {
    const int j = BurstNode(T, utime);
    if (j >= 0) { best = j; aliased = true; }
  } else if (u01_(rng_) < prm_.pr_alias) {
    const int j = AliasedNode(T);
    if (j >= 0) { best = j; aliased = true; }
  }
  place_match_t pm;
  pm.utime = utime;
  pm.seq = seq_pr_++;
  pm.simulated = true;
  pm.node_id = best;
  pm.x = db_[best].p.x();
  pm.y = db_[best].p.y();
  pm.heading_rad = db_[best].heading;
  pm.probability = static_cast<float>(aliased ? 0.5 + 0.35 * u01_(rng_) : 0.55 + 0.4 * u01_(rng_));
  pm.confidence = static_cast<float>(0.2 + 0.5 * u01_(rng_));
  pm.confident = true;
  pm.on_road = db_[best].on_road;
  pm.search = place_match_t::SEARCH_GLOBAL;
  pm.num_compared = static_cast<int32_t>(db_.size());
  pm.num_top = 1;
  pm.top_node_ids = {best};
  pm.top_probabilities = {pm.probability};
  Write(*log_, "PLACE_MATCH", pm, utime);
  ++sum_.place_msgs;
  sum_.place_aliased += aliased;
}

// GNSS: a fix around the truth (+ the drive's bias) at gnss_rate_hz, none inside an outage.
void ScenarioWriter::WriteGnss(const SE2& T, double t_s, int64_t utime) {
  if (prm_.gnss_rate_hz <= 0 || t_s < next_gnss_s_) return;
  next_gnss_s_ += 1.0 / prm_.gnss_rate_hz;
  for (size_t i = 0; i + 1 < prm_.gnss_outages.size(); i += 2)
    if (t_s >= prm_.gnss_outages[i] && t_s < prm_.gnss_outages[i] + prm_.gnss_outages[i + 1]) return;
  const Eigen::Vector2d e(gnss_n01_(gnss_rng_), gnss_n01_(gnss_rng_));
  const map::LatLon ll = map_.projection().Reverse(T.translation() + gnss_bias_ + prm_.gnss_sigma_m * e);
  gnss_fix_t fix{};
  fix.utime = utime;
  fix.seq = seq_gnss_++;
  fix.simulated = true;
  fix.latitude_deg = ll.lat_deg;
  fix.longitude_deg = ll.lon_deg;
  const double v = prm_.gnss_sigma_m * prm_.gnss_sigma_m;
  fix.cov_enu[0] = fix.cov_enu[4] = v;
  fix.cov_enu[8] = 4.0 * v;  // vertical: twice the horizontal sigma, as receivers report
  fix.fix_type = gnss_fix_t::FIX_SINGLE;
  Write(*log_, "GNSS", fix, utime);
  ++sum_.gnss_msgs;
}

// LANDMARK_OBS: the map features in range (missed with lm_miss), plus Poisson clutter.
void ScenarioWriter::WriteLandmarks(const SE2& T, int64_t utime) {
  landmark_obs_t lo;
  lo.utime = utime;
  lo.seq = seq_lm_++;
  lo.simulated = true;
  auto add = [&](double xb, double yb, int8_t cls) {
    lo.x.push_back(static_cast<float>(xb));
    lo.y.push_back(static_cast<float>(yb));
    const float v = static_cast<float>(prm_.lm_noise_m * prm_.lm_noise_m);
    lo.cov.push_back({v, 0.0f, v});
    lo.class_id.push_back(cls);
    lo.width.push_back(-1.0f);
    lo.height.push_back(-1.0f);
  };
  if (features_.size() > 0) {
    for (const auto& nb : features_.WithinRadius(T.translation(), prm_.lm_range_m)) {
      if (u01_(rng_) < prm_.lm_miss) continue;
      const auto& ft = features_.features()[nb.index];
      const Eigen::Vector2d pb = T.Inverse() * feature_truth_[nb.index];
      add(pb.x() + prm_.lm_noise_m * n01_(rng_), pb.y() + prm_.lm_noise_m * n01_(rng_), ClassOfKind(ft.kind));
    }
  }
  std::poisson_distribution<int> clutter(prm_.lm_clutter > 0 ? prm_.lm_clutter : 1e-9);
  const int nc = prm_.lm_clutter > 0 ? clutter(rng_) : 0;
  for (int c = 0; c < nc; ++c) {
    const double r = prm_.lm_range_m * std::sqrt(u01_(rng_)), a = 2 * M_PI * u01_(rng_);
    add(r * std::cos(a), r * std::sin(a), landmark_obs_t::CLASS_UNKNOWN);
  }
  lo.num = static_cast<int32_t>(lo.x.size());
  sum_.landmark_dets += lo.num;
  Write(*log_, "LANDMARK_OBS", lo, utime);
  ++sum_.landmark_msgs;
}

// VO_DELTA of frame k (k >= 1): the true increment through the error model (or the real
// odometry), in VO units for mono.
void ScenarioWriter::WriteVo(size_t k, int64_t utime) {
  const int f = frames_[k];
  const int fp = frames_[k - 1];
  // Across the kidnapping jump the vehicle keeps driving: the increment is that of the new
  // stretch (f - 1 -> f), not the jump.
  const int fa = (static_cast<int>(k) == sum_.kidnap_frame) ? std::max(f - 1, 0) : fp;
  SE2 d_true = Between(drive_.T_map_body[fa], drive_.T_map_body[f]);
  SE2 d_meas;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  const double len = d_true.translation().norm();
  if (!real_odo_.empty()) {
    d_meas = Between(real_odo_[fa], real_odo_[f]);
  } else {
    const double as = std::exp(-len / 150.0), ar = std::exp(-len / 100.0);
    e_s_ = e_s_ * as + prm_.trans_pct / 100.0 * kS * std::sqrt(1 - as * as) * n01_(rng_);
    w_bias_ = w_bias_ * ar + prm_.rot_deg_per_m * kR * M_PI / 180.0 * std::sqrt(1 - ar * ar) * n01_(rng_);
    const double sw = 0.01 * std::sqrt(len), sh = 0.02 * M_PI / 180.0 * std::sqrt(len);
    d_meas = SE2((1 + e_s_) * d_true.x + sw * n01_(rng_), (1 + e_s_) * d_true.y + sw * n01_(rng_),
                 d_true.theta + w_bias_ * len + sh * n01_(rng_));
    cov(0, 0) = cov(1, 1) = sw * sw + std::pow(0.01 * len, 2);
    cov(2, 2) = sh * sh;
  }
  odom_metric_ = odom_metric_ * d_meas;
  vo_seq_.push_back(odom_metric_);
  double scale = 1.0;
  if (prm_.mono) {
    log_s_ += prm_.mono_scale_drift_per_sqrt_m * std::sqrt(len) * n01_(rng_);
    scale = std::exp(log_s_);
  }
  const SE2 d_out(d_meas.x / scale, d_meas.y / scale, d_meas.theta);
  if (prm_.mono) cov.topLeftCorner<2, 2>() /= scale * scale;
  odom_ = odom_ * d_out;
  odom_dist_ += d_out.translation().norm();

  vo_delta_t vo{};
  vo.utime = utime;
  vo.seq = seq_vo_++;
  vo.prev_utime = prev_vo_utime_ >= 0 ? prev_vo_utime_ : utime - 100000;  // first: one 10 Hz period
  vo.status = vo_delta_t::STATUS_OK;
  vo.kind = prm_.mono ? vo_delta_t::KIND_MONO : vo_delta_t::KIND_STEREO;
  vo.simulated = true;
  // Camera frame: x right = -left, y down, z forward; yaw left = rotation about -y.
  double tn = 1.0;
  if (prm_.mono) tn = std::max(1e-9, std::hypot(d_out.x, d_out.y));
  vo.t_prev_cur[0] = -d_out.y / (prm_.mono ? tn : 1.0);
  vo.t_prev_cur[1] = 0.0;
  vo.t_prev_cur[2] = d_out.x / (prm_.mono ? tn : 1.0);
  vo.q_prev_cur[0] = std::cos(d_out.theta / 2);
  vo.q_prev_cur[1] = 0.0;
  vo.q_prev_cur[2] = -std::sin(d_out.theta / 2);
  vo.q_prev_cur[3] = 0.0;
  for (double& c : vo.cov_6dof) c = 0.0;
  vo.cov_6dof[0] = vo.cov_6dof[14] = cov(1, 1);
  vo.cov_6dof[7] = 1e-4;
  vo.cov_6dof[28] = cov(2, 2);
  vo.dx = d_out.x;
  vo.dy = d_out.y;
  vo.dheading = d_out.theta;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) vo.cov_planar[r * 3 + c] = cov(r, c);
  vo.odom_x = odom_.x;
  vo.odom_y = odom_.y;
  vo.odom_heading = odom_.theta;
  vo.odom_distance = odom_dist_;
  vo.inliers = 200;
  vo.reproj_error_px = 0.5f;
  vo.parallax_px = 5.0f;
  vo.ground_scale = prm_.mono ? static_cast<float>(scale * (1.0 + prm_.ground_scale_rel_std * n01_(rng_))) : -1.0f;
  Write(*log_, "VO_DELTA", vo, utime);
  prev_vo_utime_ = utime;
  ++sum_.vo_msgs;
}

ScenarioSummary ScenarioWriter::Run() {
  frames_ = FrameOrder(drive_, prm_, &sum_);
  real_odo_ = RealOdometry(drive_, prm_);
  BuildDatabase();
  OpenLog();
  WriteConfig();
  e_s_ = prm_.trans_pct / 100.0 * kS * n01_(rng_);
  w_bias_ = prm_.rot_deg_per_m * kR * M_PI / 180.0 * n01_(rng_);
  log_s_ = std::log(prm_.mono_scale);
  for (size_t k = 0; k < frames_.size(); ++k) {
    const int f = frames_[k];
    // Scenario time: the drive's own times, shifted after a kidnapping so they stay monotonic.
    const double time_s = (sum_.kidnap_frame >= 0 && static_cast<int>(k) >= sum_.kidnap_frame)
                              ? drive_.times_s[frames_[sum_.kidnap_frame - 1]] + 0.1 * (k - sum_.kidnap_frame + 1)
                              : drive_.times_s[f];
    const int64_t utime = kEpochUs + static_cast<int64_t>(std::llround(time_s * 1e6));
    const SE2& T = drive_.T_map_body[f];
    WriteGroundTruth(f, T, utime);
    // PLACE_MATCH at pr_rate_hz.
    if (prm_.pr_rate_hz > 0 && time_s - drive_.times_s[0] >= next_pr_s_ && !db_.empty()) {
      next_pr_s_ += 1.0 / prm_.pr_rate_hz;
      WritePlaceMatch(T, utime);
    }
    WriteLandmarks(T, utime);
    WriteGnss(T, time_s - drive_.times_s[0], utime);
    gt_seq_.push_back(T);
    if (k == 0) {
      vo_seq_.push_back(odom_metric_);
      continue;
    }
    WriteVo(k, utime);
  }
  sum_.frames = static_cast<int>(frames_.size());
  sum_.length_m = 0;
  for (size_t i = 1; i < gt_seq_.size(); ++i)
    if (static_cast<int>(i) != sum_.kidnap_frame)
      sum_.length_m += (gt_seq_[i].translation() - gt_seq_[i - 1].translation()).norm();
  if (sum_.kidnap_frame < 0) {
    const eval::SegmentErrors seg = eval::KittiSegmentErrors(vo_seq_, gt_seq_);
    sum_.vo_t_rel_pct = seg.t_rel_pct;
    sum_.vo_r_rel_deg_per_m = seg.r_rel_deg_per_m;
  }
  return sum_;
}

}  // namespace

ScenarioSummary GenerateScenario(const Drive& drive, const map::Map& map,
                                 const ScenarioParams& params, const std::string& log_path) {
  // Out-of-range settings (an aliasing probability above 1, a negative rate) would write a log of
  // silent garbage: refuse them, naming the field.
  const std::string e = params::Check(params);
  if (!e.empty()) throw Error("scenario: " + e);
  ScenarioWriter w(drive, map, params, log_path);
  return w.Run();
}

}  // namespace maploc::mcl
