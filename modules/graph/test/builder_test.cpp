// The online graph builder on a simulated drive with known ground truth.
#include <map>
#include <random>

#include <Eigen/LU>
#include <catch2/catch.hpp>

#include "maploc/graph/builder.hpp"

using namespace maploc;
using namespace maploc::graph;

namespace {

struct Drive {
  std::vector<SE2> truth;                 // T_map_body per frame
  std::vector<Eigen::Vector2d> landmarks; // map frame
};

// 10 Hz, 1.5 m/s on a rounded rectangle (straights and 90 deg turns), landmarks along it.
Drive MakeDrive(int frames) {
  Drive d;
  SE2 T(10.0, 5.0, 0.3);
  for (int k = 0; k < frames; ++k) {
    d.truth.push_back(T);
    const double phase = std::fmod(k, 150.0);
    const double yaw_rate = phase < 100 ? 0.0 : (M_PI / 2) / 5.0;  // 90 deg over 5 s
    T = T * SE2(0.15, 0.0, yaw_rate * 0.1);
  }
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> side(-8, 8);
  for (int k = 0; k < frames; k += 25) {
    const SE2& P = d.truth[k];
    d.landmarks.push_back(P * Eigen::Vector2d(side(rng), side(rng) > 0 ? 6.0 : -6.0));
  }
  return d;
}

struct RunResult {
  double mcl_rms = 0, smoothed_rms = 0;
  GraphBuilder* builder = nullptr;
};

}  // namespace

TEST_CASE("The builder smooths noisy global poses below the filter's error", "[graph][builder]") {
  const int frames = 600;
  const Drive drive = MakeDrive(frames);
  // Half of the landmarks are surveyed map features (known covariance -> fixed nodes).
  std::vector<MapFeature> features;
  for (size_t j = 0; j < drive.landmarks.size(); j += 2) {
    MapFeature f;
    f.id = static_cast<int32_t>(100 + j);
    f.p_map = drive.landmarks[j];
    f.cov_m2 = 0.01 * Eigen::Matrix2d::Identity();
    f.cov_known = true;
    features.push_back(f);
  }
  BuilderParams p;
  GraphBuilder builder(p, std::make_shared<PointFeatureMap>(features));

  std::mt19937 rng(6);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double sigma_odom_xy = 0.01, sigma_odom_th = 0.002;  // per 0.15 m step
  const double heading_bias = 0.0005;                        // rad per step: drift
  const double sigma_mcl_xy = 1.0, sigma_mcl_th = 0.03;
  const double sigma_obs = 0.15;
  SE2 T_odom;  // integrated noisy odometry
  double mcl_se = 0, smoothed_se = 0;
  int evaluated = 0;
  for (int k = 0; k < frames; ++k) {
    const int64_t utime = 1'000'000'000 + int64_t{k} * 100'000;
    OdometryIncrement odo;
    odo.utime = utime;
    if (k > 0) {
      const SE2 d = Between(drive.truth[k - 1], drive.truth[k]);
      odo.set_T_prev_cur(SE2(d.x + sigma_odom_xy * n01(rng), d.y + sigma_odom_xy * n01(rng),
                           d.theta + heading_bias + sigma_odom_th * n01(rng)));
    }
    T_odom = T_odom * odo.T_prev_cur();
    odo.T_odom_body = T_odom;
    odo.cov = Eigen::Vector3d(sigma_odom_xy * sigma_odom_xy, sigma_odom_xy * sigma_odom_xy,
                              std::pow(sigma_odom_th + heading_bias, 2)).asDiagonal();
    builder.AddOdometry(odo);

    GlobalPoseInput g;
    g.utime = utime;
    g.valid = true;
    const SE2& Tt = drive.truth[k];
    g.T_map_body = SE2(Tt.x + sigma_mcl_xy * n01(rng), Tt.y + sigma_mcl_xy * n01(rng), Tt.theta + sigma_mcl_th * n01(rng));
    g.cov = Eigen::Vector3d(sigma_mcl_xy * sigma_mcl_xy, sigma_mcl_xy * sigma_mcl_xy, sigma_mcl_th * sigma_mcl_th).asDiagonal();
    builder.AddGlobalPose(g);

    TracksInput tr;
    tr.utime = utime;
    for (size_t j = 0; j < drive.landmarks.size(); ++j) {
      const Eigen::Vector2d p_body = Tt.Inverse() * drive.landmarks[j];
      if (p_body.norm() > 15.0) continue;
      TrackObservation o;
      o.track_id = static_cast<int32_t>(j);
      // The tracker's estimate lives in the (drifting) odometry frame.
      o.p_odom = T_odom * (p_body + Eigen::Vector2d(sigma_obs * n01(rng), sigma_obs * n01(rng)));
      o.cov = sigma_obs * sigma_obs * Eigen::Matrix2d::Identity();
      o.observed = true;
      tr.tracks.push_back(o);
    }
    builder.AddTracks(tr);

    if (k % 5 == 4) {  // 2 Hz
      const Summary s = builder.Optimize();
      REQUIRE(s.IsSolutionUsable());
      const SmoothedPose sp = builder.Smoothed();
      REQUIRE(sp.valid);
      if (k > 100) {  // after the start-up transient
        smoothed_se += (sp.T_map_body.translation() - Tt.translation()).squaredNorm();
        mcl_se += (g.T_map_body.translation() - Tt.translation()).squaredNorm();
        ++evaluated;
      }
    }
  }
  const double mcl_rms = std::sqrt(mcl_se / evaluated), smoothed_rms = std::sqrt(smoothed_se / evaluated);
  const BuilderCounters& c = builder.counters();
  INFO("MCL RMS " << mcl_rms << " m, smoothed RMS " << smoothed_rms << " m, keyframes " << c.keyframes
                  << ", landmarks " << c.landmarks << ", fixed " << c.landmarks_fixed << ", gated priors "
                  << c.priors_gated);
  // MCL RMS is sqrt(2) sigma = 1.41 m. Averaging ~10 s of independent priors (inflated x3)
  // through drift-limited odometry should cut that several-fold; 0.5x is a loose bound.
  REQUIRE(mcl_rms == Approx(std::sqrt(2.0) * sigma_mcl_xy).epsilon(0.2));
  REQUIRE(smoothed_rms < 0.5 * mcl_rms);
  // Keyframe rule: 90 m of driving at 0.15 m per frame -> one keyframe per 2 frames (0.3 m),
  // the turns (2.25 deg per frame) never reach 20 deg first.
  REQUIRE(c.keyframes >= frames / 2 - 5);
  REQUIRE(c.keyframes <= frames / 2 + 5);
  REQUIRE(c.bad_input == 0);
  // Surveyed landmarks are fixed on their features; the others land near the truth.
  REQUIRE(c.landmarks == static_cast<int64_t>(drive.landmarks.size()));
  // Ambiguous landmarks (two features in the gate) wait, so not all are fixed; none wrongly.
  REQUIRE(c.landmarks_fixed >= static_cast<int64_t>(features.size()) * 3 / 4);
  for (const LandmarkEstimate& l : builder.Landmarks()) {
    const Eigen::Vector2d truth = drive.landmarks[l.track_id];
    INFO("track " << l.track_id << " fixed " << l.fixed << " error " << (l.p_map - truth).norm()
                   << " truth " << truth.transpose() << " est " << l.p_map.transpose() << " cov " << l.cov.trace());
    if (l.fixed) {
      REQUIRE(l.feature_id == 100 + l.track_id);
      REQUIRE((l.p_map - truth).norm() < 1e-9);
    } else {
      REQUIRE((l.p_map - truth).norm() < 1.0);
      REQUIRE(l.cov.trace() > 0.0);
    }
  }
}

TEST_CASE("The builder counts bad input instead of throwing", "[graph][builder]") {
  GraphBuilder b(BuilderParams{});
  OdometryIncrement o;
  o.utime = 1;
  o.cov = Eigen::Matrix3d::Identity() * 1e-4;
  b.AddOdometry(o);
  GlobalPoseInput g;
  g.utime = 1;
  g.valid = true;
  g.cov = Eigen::Matrix3d::Identity();
  g.cov(0, 0) = -1;  // not a covariance
  b.AddGlobalPose(g);
  REQUIRE(b.counters().bad_input == 1);
  REQUIRE(b.started());  // dead reckoning from the first VO frame
  REQUIRE_FALSE(b.aligned());
  REQUIRE_FALSE(b.Smoothed().valid);
  REQUIRE(b.Optimize().termination == Termination::kNoVariables);  // one pose, the gauge
  g.cov = Eigen::Matrix3d::Identity();
  g.utime = 5'000'000;  // no VO frame near this time
  b.AddGlobalPose(g);
  REQUIRE(b.counters().priors_unmatched_time == 1);
  g.utime = 1;
  b.AddGlobalPose(g);
  REQUIRE(b.aligned());
  o.utime = 2;
  o.T_odom_body = SE2(std::nan(""), 0, 0);
  b.AddOdometry(o);
  REQUIRE(b.counters().bad_input == 2);
  REQUIRE(b.Optimize().IsSolutionUsable());
  BuilderParams bad;
  bad.keyframe_distance_m = -1;
  REQUIRE_THROWS_WITH(GraphBuilder(bad), Catch::Contains("keyframe_distance_m"));
}

TEST_CASE("Dead reckoning before the first global pose is moved rigidly into the map frame", "[graph][builder]") {
  // 20 m straight with exact odometry and a landmark seen on the way, then one global pose: the
  // whole graph (poses and landmark) must land on the ground truth of the map frame.
  GraphBuilder b(BuilderParams{});
  const SE2 T_map_odom(50, -20, 0.7);
  const Eigen::Vector2d l_odom(10, 5);
  for (int k = 0; k <= 40; ++k) {
    OdometryIncrement o;
    o.utime = 1000 + int64_t{k} * 100'000;
    o.set_T_prev_cur(k == 0 ? SE2() : SE2(0.5, 0, 0));
    o.T_odom_body = SE2(0.5 * k, 0, 0);
    o.cov = Eigen::Matrix3d::Identity() * 1e-6;
    b.AddOdometry(o);
    TracksInput t;
    t.utime = o.utime;
    TrackObservation obs;
    obs.track_id = 3;
    obs.p_odom = l_odom;
    obs.cov = 0.01 * Eigen::Matrix2d::Identity();
    obs.observed = true;
    t.tracks.push_back(obs);
    b.AddTracks(t);
  }
  REQUIRE(b.Optimize().IsSolutionUsable());
  REQUIRE_FALSE(b.Smoothed().valid);
  GlobalPoseInput g;
  g.utime = 1000 + 40 * 100'000;
  g.valid = true;
  g.T_map_body = T_map_odom * SE2(20, 0, 0);
  g.cov = Eigen::Matrix3d::Identity() * 0.01;
  b.AddGlobalPose(g);
  REQUIRE(b.aligned());
  REQUIRE(b.Optimize().IsSolutionUsable());
  const SmoothedPose sp = b.Smoothed();
  REQUIRE(sp.valid);
  REQUIRE((sp.T_map_body.translation() - g.T_map_body.translation()).norm() < 1e-6);
  const Variable& first = b.graph().variables()[b.graph().VariableIndex(0)];
  REQUIRE((first.value.head<2>() - T_map_odom.translation()).norm() < 1e-6);
  REQUIRE(b.Landmarks().size() == 1);
  REQUIRE((b.Landmarks()[0].p_map - T_map_odom * l_odom).norm() < 1e-6);
}

TEST_CASE("A jumping global pose is gated until it persists", "[graph][builder]") {
  BuilderParams p;
  GraphBuilder b(p);
  for (int k = 0; k <= 200; ++k) {
    OdometryIncrement o;
    o.utime = int64_t{k} * 100'000;
    o.set_T_prev_cur(k == 0 ? SE2() : SE2(0.3, 0, 0));
    o.T_odom_body = SE2(0.3 * k, 0, 0);
    o.cov = Eigen::Matrix3d::Identity() * 1e-6;
    b.AddOdometry(o);
    GlobalPoseInput g;
    g.utime = o.utime;
    g.valid = true;
    // The filter jumps 30 m sideways (a wrong mode) from frame 100 on.
    g.T_map_body = SE2(0.3 * k, k >= 100 ? 30.0 : 0.0, 0);
    g.cov = Eigen::Matrix3d::Identity() * 0.25;
    b.AddGlobalPose(g);
    if (k % 5 == 4) b.Optimize();
    if (k == 100 + p.prior_max_consecutive_gated - 1) {
      // Mahalanobis distance of a 30 m jump with sigma sqrt(3 * 0.25) m: far beyond chi2(3, 0.999).
      REQUIRE(b.counters().priors_gated == p.prior_max_consecutive_gated);
      REQUIRE(std::abs(b.Smoothed().T_map_body.y) < 0.5);
    }
  }
  // A persisting jump is a relocalisation: after prior_max_consecutive_gated rejections the graph
  // restarts on the filter and follows it.
  REQUIRE(b.counters().priors_gated == p.prior_max_consecutive_gated);
  REQUIRE(b.counters().resets == 1);
  REQUIRE(std::abs(b.Smoothed().T_map_body.y - 30.0) < 0.5);
  REQUIRE(b.graph().num_poses() < 110);  // only the keyframes since the restart
}

namespace {
// A pole passed twice under two track ids (a revisit: the tracker starts a new track); returns
// the feature id each track's landmark was matched to (-1: none).
std::map<int32_t, int32_t> RevisitMatches(int feature_reuse_keyframes) {
  BuilderParams p;
  p.feature_reuse_keyframes = feature_reuse_keyframes;
  MapFeature pole;
  pole.id = 42;
  pole.p_map = Eigen::Vector2d(10.0, 5.0);
  pole.cov_m2 = 0.01 * Eigen::Matrix2d::Identity();
  pole.cov_known = true;
  GraphBuilder b(p, std::make_shared<PointFeatureMap>(std::vector<MapFeature>{pole}));
  std::mt19937 rng(4);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int k = 0; k < 600; ++k) {  // 0.1 m per frame along x: 60 m, a keyframe every 2 frames
    const int64_t utime = 1'000'000 + int64_t{k} * 100'000;
    const SE2 T(0.1 * k, 0.0, 0.0);
    OdometryIncrement o;
    o.utime = utime;
    o.set_T_prev_cur(k == 0 ? SE2() : SE2(0.1, 0.0, 0.0));
    o.T_odom_body = T;
    o.cov = 1e-6 * Eigen::Matrix3d::Identity();
    b.AddOdometry(o);
    GlobalPoseInput g;
    g.utime = utime;
    g.T_map_body = SE2(T.x + 0.3 * n01(rng), T.y + 0.3 * n01(rng), 0.0);
    g.cov = Eigen::Vector3d(0.09, 0.09, 0.001).asDiagonal();
    g.valid = true;
    b.AddGlobalPose(g);
    // Track 1 sees the pole for x in [0, 20) m, track 2 for x in [40, 60) m: 100 keyframes apart.
    const double x = 0.1 * k;
    if (x < 20.0 || x >= 40.0) {
      TracksInput tr;
      tr.utime = utime;
      TrackObservation obs;
      obs.track_id = x < 20.0 ? 1 : 2;
      obs.p_odom = pole.p_map + Eigen::Vector2d(0.05 * n01(rng), 0.05 * n01(rng));
      obs.cov = 0.01 * Eigen::Matrix2d::Identity();
      obs.observed = true;
      tr.tracks.push_back(obs);
      b.AddTracks(tr);
    }
    if (k % 5 == 4) REQUIRE(b.Optimize().IsSolutionUsable());
  }
  std::map<int32_t, int32_t> out;
  for (const LandmarkEstimate& l : b.Landmarks()) out[l.track_id] = l.feature_id;
  return out;
}
}  // namespace

TEST_CASE("A map feature is matched again on a revisit under a new track id", "[graph][builder]") {
  // Reuse allowed after 50 keyframes: track 2 starts 100 keyframes after track 1 was last seen.
  const auto reuse = RevisitMatches(50);
  REQUIRE(reuse.size() == 2);
  CHECK(reuse.at(1) == 42);
  CHECK(reuse.at(2) == 42);
  // Strict one feature - one landmark for the whole drive: the second pass stays unmatched.
  const auto strict = RevisitMatches(0);
  REQUIRE(strict.size() == 2);
  CHECK(strict.at(1) == 42);
  CHECK(strict.at(2) == -1);
}
