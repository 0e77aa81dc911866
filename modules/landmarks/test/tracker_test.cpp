// Tracker behaviour on hand-made scans: bad input, existence algebra, classes, dimensions.
#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/landmarks/motion.hpp"
#include "test_util.hpp"

using namespace maploc::landmarks;
using namespace maploc::landmarks::test;
using maploc::SE2;

namespace {

Detection Det(double x, double y, int cls = 1, double sigma = 0.2, double width = -1.0) {
  Detection d;
  d.x_body_m = x;
  d.y_body_m = y;
  d.cov_body = sigma * sigma * Eigen::Matrix2d::Identity();
  d.class_id = cls;
  d.width_m = width;
  return d;
}

ObservationSet Scan(int64_t utime, std::vector<Detection> dets) {
  ObservationSet o;
  o.utime = utime;
  o.detections = std::move(dets);
  return o;
}

MotionInput At(double x = 0, double y = 0, double th = 0) {
  MotionInput m;
  m.T_odom_body = SE2(x, y, th);
  return m;
}

const Track* FindOrNull(const Tracker& t, int32_t id) {
  for (const Track& tr : t.tracks()) {
    if (tr.id == id) return &tr;
  }
  return nullptr;
}

const Track* Find(const Tracker& t, int32_t id) {
  const Track* tr = FindOrNull(t, id);
  REQUIRE(tr != nullptr);
  return tr;
}

double Odds(double r) { return r / (1.0 - r); }

}  // namespace

TEST_CASE("Garbage detections and poses are counted and never crash the tracker", "[landmarks][tracker]") {
  Tracker tracker{TrackerParams{}};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Detection> dets = {Det(10, 2)};  // the one good detection
  dets.push_back(Det(nan, 1));
  dets.push_back(Det(1, inf));
  dets.push_back(Det(1e9, 0));
  Detection bad_cov = Det(5, 5);
  bad_cov.cov_body(0, 1) = nan;
  dets.push_back(bad_cov);
  Detection nan_width = Det(5, -5);
  nan_width.width_m = nan;
  dets.push_back(nan_width);
  dets.push_back(Det(3, 3, /*cls=*/99));
  dets.push_back(Det(3, -3, /*cls=*/-1));
  Detection neg_cov = Det(-8, 1);
  neg_cov.cov_body = -Eigen::Matrix2d::Identity();  // finite but not PD: default sigma
  dets.push_back(neg_cov);
  Detection zero_cov = Det(-8, -6);
  zero_cov.cov_body.setZero();
  dets.push_back(zero_cov);

  const StepReport& r = tracker.Step(Scan(1000, dets), At());
  REQUIRE(r.status == StepStatus::kOk);
  REQUIRE(r.num_detections == 10);
  REQUIRE(r.num_valid == 3);
  REQUIRE(tracker.counters().invalid_detections == 5);
  REQUIRE(tracker.counters().bad_class == 2);
  REQUIRE(tracker.counters().cov_defaulted == 2);
  REQUIRE(r.num_births == 3);
  REQUIRE(r.detection_track_id[0] >= 0);
  for (int i = 1; i <= 7; ++i) REQUIRE(r.detection_track_id[i] == -1);
  for (const Track& t : tracker.tracks()) REQUIRE(t.cov_odom.allFinite());

  // Bad poses and time going backwards skip the scan and leave the tracks untouched.
  const size_t n = tracker.tracks().size();
  MotionInput bad = At(nan, 0, 0);
  REQUIRE(tracker.Step(Scan(2000, {Det(10, 2)}), bad).status == StepStatus::kBadPose);
  bad = At(0, 0, 0);
  bad.cov_rel(2, 2) = -1.0;
  REQUIRE(tracker.Step(Scan(2000, {Det(10, 2)}), bad).status == StepStatus::kBadPose);
  bad.cov_rel(2, 2) = inf;
  REQUIRE(tracker.Step(Scan(2000, {Det(10, 2)}), bad).status == StepStatus::kBadPose);
  REQUIRE(tracker.Step(Scan(500, {Det(10, 2)}), At()).status == StepStatus::kTimeReversed);
  REQUIRE(tracker.counters().scans_skipped == 4);
  REQUIRE(tracker.tracks().size() == n);
  // An empty scan is fine.
  REQUIRE(tracker.Step(Scan(3000, {}), At()).status == StepStatus::kOk);
}

TEST_CASE("Detections beyond capacity are dropped and counted", "[landmarks][tracker]") {
  TrackerParams p;
  p.max_detections = 4;
  p.max_tracks = 6;
  Tracker tracker(p);
  std::vector<Detection> dets;
  for (int i = 0; i < 10; ++i) dets.push_back(Det(5.0 + 2.0 * i, 0.0));
  tracker.Step(Scan(1, dets), At());
  REQUIRE(tracker.counters().dropped_detections == 6);
  REQUIRE(tracker.tracks().size() == 4);
  std::vector<Detection> far;
  for (int i = 0; i < 4; ++i) far.push_back(Det(5.0 + 2.0 * i, 20.0));
  tracker.Step(Scan(2, far), At());
  REQUIRE(tracker.tracks().size() == 6);
  REQUIRE(tracker.counters().births_dropped == 2);
}

TEST_CASE("Existence odds follow the Bayesian miss and hit factors", "[landmarks][tracker]") {
  // With survival 1: a miss multiplies the odds r/(1-r) by (1 - PD PG); a hit exactly at the
  // predicted position multiplies them by 1 - PD PG + PD g / lambda with g = 1/(2 pi sqrt|S|).
  TrackerParams p;
  p.survival_prob = 1.0;
  p.clutter_density = 0.05;
  p.process_noise_m2_per_scan = 0.0;
  p.delete_existence = 1e-6;  // three misses take r from 0.5 to ~1e-3: keep the track
  p.confirm_m = 5;  // stay tentative: we only look at the existence
  p.confirm_n = 31;
  Tracker tracker(p);
  const double sigma = 0.5;
  const int32_t id = tracker.Step(Scan(1, {Det(10, 0, 1, sigma)}), At()).detection_track_id[0];
  const double pd_pg = p.detection_prob * (1.0 - std::exp(-0.5 * p.gate_chi2));
  double odds = Odds(p.initial_existence);
  REQUIRE(Odds(Find(tracker, id)->existence) == Approx(odds));
  for (int k = 0; k < 3; ++k) {
    tracker.Step(Scan(2 + k, {}), At());
    odds *= 1.0 - pd_pg;
    REQUIRE(Odds(Find(tracker, id)->existence) == Approx(odds).epsilon(1e-9));
  }
  // The track covariance is still the birth measurement's: S = 2 sigma² I.
  const double det_s = std::pow(2.0 * sigma * sigma, 2);
  const double g = 1.0 / (2.0 * M_PI * std::sqrt(det_s));
  tracker.Step(Scan(10, {Det(10, 0, 1, sigma)}), At());
  odds *= 1.0 - pd_pg + p.detection_prob * g / p.clutter_density;
  REQUIRE(Odds(Find(tracker, id)->existence) == Approx(odds).epsilon(1e-9));
}

TEST_CASE("Tracks outside the field of view are neither missed nor deleted", "[landmarks][tracker]") {
  TrackerParams p;
  p.half_fov_rad = M_PI / 4;  // +-45 deg forward
  p.confirm_m = 1;
  Tracker tracker(p);
  const int32_t id = tracker.Step(Scan(1, {Det(10, 0)}), At()).detection_track_id[0];
  const double r0 = Find(tracker, id)->existence;
  // Turn around: the landmark is behind, out of view, for many scans.
  for (int k = 0; k < 50; ++k) tracker.Step(Scan(2 + k, {}), At(0, 0, M_PI));
  const Track* t = Find(tracker, id);
  REQUIRE(t != nullptr);
  REQUIRE(t->consecutive_misses == 0);
  REQUIRE(t->existence == Approx(r0 * std::pow(p.survival_prob, 50)));
  // Facing it again, misses count.
  tracker.Step(Scan(100, {}), At());
  REQUIRE(Find(tracker, id)->consecutive_misses == 1);
}

TEST_CASE("Classes must match and close landmarks keep separate tracks", "[landmarks][tracker]") {
  Tracker tracker{TrackerParams{}};
  // Two landmarks of different class at the same spot, two of the same class 1.0 m apart with
  // 5 cm noise (gate radius ~0.2 m): four tracks, each fed only by its own landmark.
  const std::vector<Detection> dets = {Det(10, 0, 1, 0.05), Det(10, 0, 2, 0.05),  //
                                       Det(15, 0, 3, 0.05), Det(15, 1.0, 3, 0.05)};
  std::vector<int32_t> ids;
  for (int k = 0; k < 10; ++k) {
    const StepReport& r = tracker.Step(Scan(1 + k, dets), At());
    if (k == 0) ids = r.detection_track_id;
    REQUIRE(r.detection_track_id == ids);
  }
  REQUIRE(tracker.tracks().size() == 4);
  for (const Track& t : tracker.tracks()) REQUIRE(t.confirmed);
}

TEST_CASE("Optimal association resolves a conflict that greedy gets wrong", "[landmarks][tracker]") {
  // Tracks A at (10, 0) and B at (10, 0.8), sigma 0.2 (S = 0.08 I). Detection d0 at (10, 0.35):
  // d² 1.53 to A, 2.53 to B; d1 at (10, -0.7): d² 6.1 to A, outside B's gate. Greedy takes A-d0
  // (cheapest) and leaves B missed (1.53 + 9.21 = 10.74); the optimum is A-d1, B-d0 (8.66).
  for (const Association assoc : {Association::kHungarian, Association::kGreedy}) {
    TrackerParams p;
    p.confirm_m = 1;
    p.association = assoc;
    Tracker tracker(p);
    const StepReport r0 = tracker.Step(Scan(1, {Det(10, 0), Det(10, 0.8)}), At());
    const int32_t a = r0.detection_track_id[0], b = r0.detection_track_id[1];
    const StepReport& r1 = tracker.Step(Scan(2, {Det(10, 0.35), Det(10, -0.7)}), At());
    if (assoc == Association::kHungarian) {
      REQUIRE(r1.detection_track_id[0] == b);
      REQUIRE(r1.detection_track_id[1] == a);
    } else {
      REQUIRE(r1.detection_track_id[0] == a);
      REQUIRE(r1.num_births == 0);  // d1 falls in confirmed A's gate: suppressed, not a new track
      REQUIRE(FindOrNull(tracker, b)->consecutive_misses == 1);
    }
  }
}

TEST_CASE("Dimensions are the running mean of the known widths", "[landmarks][tracker]") {
  // 200 widths with noise 0.05 m: the mean is within 4 sigma / sqrt(n) of the true 0.4 m;
  // unknown widths (<= 0) do not enter.
  Tracker tracker{TrackerParams{}};
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.05);
  int32_t id = -1;
  for (int k = 0; k < 200; ++k) {
    std::vector<Detection> dets = {Det(12, 3, 1, 0.2, 0.4 + noise(rng))};
    if (k % 3 == 0) dets[0].width_m = -1.0;
    id = tracker.Step(Scan(1 + k, dets), At()).detection_track_id[0];
  }
  const Track* t = Find(tracker, id);
  REQUIRE(t != nullptr);
  REQUIRE(t->width_count == 133);
  REQUIRE(std::abs(t->WidthM() - 0.4) < 4 * 0.05 / std::sqrt(133.0));
  REQUIRE(t->HeightM() < 0.0);
}

TEST_CASE("Invalid parameters are rejected with the field name", "[landmarks][tracker]") {
  TrackerParams p;
  std::string why;
  REQUIRE(p.Validate(&why));
  p.confirm_m = 7;
  REQUIRE_FALSE(p.Validate(&why));
  REQUIRE(why.find("confirm_m") != std::string::npos);
  REQUIRE_THROWS_AS(Tracker(p), maploc::Error);
  p = TrackerParams{};
  p.detection_prob = 1.0;
  REQUIRE_FALSE(p.Validate(&why));
  REQUIRE(why.find("detection_prob") != std::string::npos);
  p = TrackerParams{};
  p.gate_chi2 = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_FALSE(p.Validate(&why));
  REQUIRE(why.find("gate_chi2") != std::string::npos);
}

TEST_CASE("Extra motion noise per metre adds the lever-arm term of the drift Jacobian", "[landmarks][tracker]") {
  // One track at (10, 5), then a 2 m straight step with zero VO covariance: with
  // extra sigma s per metre the relative-motion covariance is diag((2s)², (2s)², (2h)²) and the
  // track covariance grows by exactly G diag(...) G^T (G from the drift Jacobian).
  TrackerParams p;
  p.process_noise_m2_per_scan = 0.0;
  p.extra_motion_sigma_rel = 0.05;
  p.extra_motion_sigma_heading_per_m = 0.002;
  Tracker tracker(p);
  const int32_t id = tracker.Step(Scan(1, {Det(10, 5)}), At()).detection_track_id[0];
  const Eigen::Matrix2d P0 = Find(tracker, id)->cov_odom;
  tracker.Step(Scan(2, {}), At(2, 0, 0));
  const Eigen::Matrix2d P1 = Find(tracker, id)->cov_odom;
  const Eigen::Vector3d var(std::pow(0.1, 2), std::pow(0.1, 2), std::pow(0.004, 2));
  const Eigen::Matrix<double, 2, 3> G = DriftJacobian(SE2(), SE2(2, 0, 0), Eigen::Vector2d(10, 5));
  const Eigen::Matrix2d expected = P0 + G * var.asDiagonal() * G.transpose();
  REQUIRE((P1 - expected).norm() < 1e-12);
}
