#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include "maploc/mcl/pathmap/measurement.hpp"
#include "test_features.hpp"

using namespace maploc::pathmap;
using maploc::SE2;
using maploc::MapFeature;
using maploc::pathmap::test::Feature;

namespace {
constexpr double kDeg = M_PI / 180.0;

PathMapData StraightPath(double length) {
  PathMapData d;
  const int n = static_cast<int>(length / 2.0) + 1;
  for (int i = 0; i < n; ++i) d.nodes.push_back({2.0 * i, 0.0, 0.0, i + 1 < n ? i + 1 : -1});
  return d;
}
}  // namespace

TEST_CASE("Eq 7 information zeroes the cross terms and works in degrees", "[pathmap][measurement]") {
  MeasurementParams p;
  p.node_sigma_xy_m = 1.5;
  p.node_sigma_heading_deg = 5.0;
  Eigen::Matrix3d P;
  P << 4.0, 1.0, 0.3, 1.0, 2.0, -0.2, 0.3, -0.2, 0.01;  // rad in (2,2), cross terms to drop
  const NodePoseModel m = MakeNodePoseModel(P, p);
  Eigen::Matrix2d pxy;
  pxy << 4.0 + 2.25, 1.0, 1.0, 2.0 + 2.25;
  REQUIRE((m.information.topLeftCorner<2, 2>() - pxy.inverse()).norm() < 1e-12);
  REQUIRE(m.information(0, 2) == 0.0);
  REQUIRE(m.information(1, 2) == 0.0);
  const double var_deg = 0.01 / (kDeg * kDeg) + 25.0;
  REQUIRE(m.information(2, 2) == Approx(1.0 / var_deg));
}

TEST_CASE("Eq 7 node pose likelihood by hand", "[pathmap][measurement]") {
  MeasurementParams p;
  const NodePoseModel model = MakeNodePoseModel(Eigen::Matrix3d::Zero(), p);
  PathMatch m;
  m.found = true;
  m.foot_x = 0.0;
  m.foot_y = 2.0;
  m.heading_rad = 10.0 * kDeg;
  // e = (0, 2 m, 10 deg): cost = 4 / 1.5^2 + 100 / 5^2.
  REQUIRE(NodePoseLogLikelihood(SE2(0, 0, 0), m, model, p) == Approx(-0.5 * (4.0 / 2.25 + 4.0)));
  // Errors beyond the truncation are clamped: 20 m -> 10 m, 170 deg -> 45 deg.
  m.foot_y = 20.0;
  m.heading_rad = 170.0 * kDeg;
  const double clamped = -0.5 * (100.0 / 2.25 + 45.0 * 45.0 / 25.0);
  REQUIRE(NodePoseLogLikelihood(SE2(0, 0, 0), m, model, p) == Approx(clamped));
  // No segment in range costs the same as the worst clamped error (isotropic here).
  m.found = false;
  REQUIRE(NodePoseLogLikelihood(SE2(0, 0, 0), m, model, p) == Approx(clamped));
}

TEST_CASE("Eq 8 trajectory distance sum by hand", "[pathmap][measurement]") {
  const PathMapIndex map(StraightPath(100), PathIndexParams{});
  MeasurementParams p;
  const SE2 T[2] = {SE2(-2, 0, 0), SE2(-4, 0, 0)};
  const double alpha[2] = {std::exp(-2.0 / 30.0), std::exp(-4.0 / 30.0)};
  // Particle 1 m left of the path heading along it: both past poses are 1 m off.
  REQUIRE(TrajectorySquaredDistanceSum(SE2(10, 1, 0), T, alpha, 2, map, p) == Approx(alpha[0] + alpha[1]));
  // Rotated by 0.1 rad: the past poses lie at y = 1 - 2 sin(0.1), 1 - 4 sin(0.1).
  const double d1 = 1 - 2 * std::sin(0.1), d2 = 1 - 4 * std::sin(0.1);
  REQUIRE(TrajectorySquaredDistanceSum(SE2(10, 1, 0.1), T, alpha, 2, map, p) ==
          Approx(alpha[0] * d1 * d1 + alpha[1] * d2 * d2));
  // Far from the path: each pose counts the truncation distance.
  REQUIRE(TrajectorySquaredDistanceSum(SE2(10, 60, 0), T, alpha, 2, map, p) ==
          Approx((alpha[0] + alpha[1]) * 100.0));
}

namespace {
PathMapData WithFeatures(const std::vector<Eigen::Vector2d>& f, double sigma) {
  PathMapData d = StraightPath(100);
  for (const auto& v : f) d.features.push_back(Feature(v.x(), v.y(), Eigen::Matrix2d::Identity() * sigma * sigma, 2, 0.3));
  return d;
}
LandmarkObs Obs(double x, double y, double sigma) {
  LandmarkObs z;
  z.x_body_m = x;
  z.y_body_m = y;
  z.cov_body = Eigen::Matrix2d::Identity() * sigma * sigma;
  z.class_id = 2;
  z.width_m = 0.3;
  return z;
}
}  // namespace

TEST_CASE("Landmark likelihood of one landmark by hand", "[pathmap][measurement]") {
  const PathMapIndex map(WithFeatures({{10, 0}}, 0.2), PathIndexParams{});
  MeasurementParams p;
  LandmarkScratch s;
  size_t na = 0;
  // S = 0.04 + 0.04 = 0.08 I, e = (0, 0.5): D^2 = 0.25 / 0.08.
  LandmarkObs z = Obs(10, 0.5, 0.2);
  REQUIRE(LandmarkLogLikelihood(SE2(0, 0, 0), &z, 1, 5, map, p, &s, &na) == Approx(-0.5 * 0.25 / 0.08));
  REQUIRE(na == 1);
  // Rotation: a landmark 10 m ahead of a particle facing the feature matches exactly.
  z = Obs(10, 0, 0.2);
  REQUIRE(LandmarkLogLikelihood(SE2(10, -10, M_PI / 2), &z, 1, 5, map, p, &s, &na) == Approx(0.0).margin(1e-12));
  // Outside the gate (D^2 = 1 / 0.08 = 12.5 > 9.21): a miss at log p_miss = -9.21 / 2.
  z = Obs(10, 1.0, 0.2);
  REQUIRE(LandmarkLogLikelihood(SE2(0, 0, 0), &z, 1, 5, map, p, &s, &na) == Approx(-0.5 * 9.21));
  REQUIRE(na == 0);
  // Limit 0 (node owns no feature): nothing is associated.
  z = Obs(10, 0.0, 0.2);
  REQUIRE(LandmarkLogLikelihood(SE2(0, 0, 0), &z, 1, 0, map, p, &s, &na) == Approx(-0.5 * 9.21));
}

TEST_CASE("Dimension check weight is 1 or 0.5", "[pathmap][measurement]") {
  MeasurementParams p;
  MapFeature f = Feature(0, 0, Eigen::Matrix2d::Identity(), 2, 0.3);
  LandmarkObs z = Obs(0, 0, 1);
  REQUIRE(DimensionWeight(z, f, p) == 1.0);
  z.class_id = 3;  // sign vs pole
  REQUIRE(DimensionWeight(z, f, p) == 0.5);
  z.class_id = 0;  // unknown class: no evidence against
  REQUIRE(DimensionWeight(z, f, p) == 1.0);
  z.width_m = 0.7;  // |0.7 - 0.3| = 0.4 > max(0.3, 0.15)
  REQUIRE(DimensionWeight(z, f, p) == 0.5);
  z.width_m = 0.55;  // 0.25 within tolerance
  REQUIRE(DimensionWeight(z, f, p) == 1.0);
  // In the likelihood: log(0.5) - D^2 / 2 for a mismatching class at D^2 = 3.125.
  const PathMapIndex map(WithFeatures({{10, 0}}, 0.2), PathIndexParams{});
  LandmarkScratch s;
  size_t na = 0;
  LandmarkObs w = Obs(10, 0.5, 0.2);
  w.class_id = 3;
  REQUIRE(LandmarkLogLikelihood(SE2(0, 0, 0), &w, 1, 5, map, p, &s, &na) == Approx(std::log(0.5) - 0.5 * 3.125));
  // A mismatch is associated only while it beats a miss: 0.5 exp(-D^2/2) > exp(-9.21/2), D^2 < 7.82.
  w = Obs(10, 0.8, 0.2);  // D^2 = 0.64 / 0.08 = 8: inside the gate, below the miss likelihood
  w.class_id = 3;
  REQUIRE(LandmarkLogLikelihood(SE2(0, 0, 0), &w, 1, 5, map, p, &s, &na) == Approx(-0.5 * 9.21));
  REQUIRE(na == 0);
}

TEST_CASE("Greedy association is one-to-one and limited to the node feature count", "[pathmap][measurement]") {
  MeasurementParams p;
  p.knn = 1;  // each landmark only sees its nearest feature
  LandmarkScratch s;
  std::vector<Association> acc;
  size_t na = 0;
  {
    // Two landmarks near one feature: the closer one (D^2 = 0.01/0.08) wins, the other misses.
    const PathMapIndex map(WithFeatures({{10, 0}}, 0.2), PathIndexParams{});
    const LandmarkObs z[2] = {Obs(10, 0.5, 0.2), Obs(10, -0.1, 0.2)};
    const double l = LandmarkLogLikelihood(SE2(0, 0, 0), z, 2, 5, map, p, &s, &na, &acc);
    REQUIRE(na == 1);
    REQUIRE(acc[0].landmark == 1);
    REQUIRE(l == Approx(-0.5 * 0.01 / 0.08 - 0.5 * 9.21));
  }
  {
    // knn = 2: the loser takes its second-nearest feature instead of missing.
    p.knn = 2;
    const PathMapIndex map(WithFeatures({{10, 0}, {10, 1.0}}, 0.2), PathIndexParams{});
    const LandmarkObs z[2] = {Obs(10, 0.5, 0.2), Obs(10, -0.1, 0.2)};
    LandmarkLogLikelihood(SE2(0, 0, 0), z, 2, 5, map, p, &s, &na, &acc);
    REQUIRE(na == 2);
    REQUIRE(acc[0].landmark == 1);
    REQUIRE(acc[0].feature == 0);
    REQUIRE(acc[1].landmark == 0);
    REQUIRE(acc[1].feature == 1);  // e = (0, -0.5): D^2 = 3.125
    REQUIRE(acc[1].d2 == Approx(3.125));
  }
  {
    // Three clean pairs, limit 2: the two best (smallest D^2) are kept.
    p.knn = 1;
    const PathMapIndex map(WithFeatures({{10, 0}, {20, 0}, {30, 0}}, 0.2), PathIndexParams{});
    const LandmarkObs z[3] = {Obs(10, 0.3, 0.2), Obs(20, 0.1, 0.2), Obs(30, 0.2, 0.2)};
    const double l = LandmarkLogLikelihood(SE2(0, 0, 0), z, 3, 2, map, p, &s, &na, &acc);
    REQUIRE(na == 2);
    REQUIRE(acc[0].landmark == 1);
    REQUIRE(acc[1].landmark == 2);
    REQUIRE(l == Approx(-0.5 * (0.01 + 0.04) / 0.08 - 0.5 * 9.21));
  }
}

TEST_CASE("Landmark Mahalanobis distance matches the explicit formula for random poses", "[pathmap][measurement]") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int t = 0; t < 200; ++t) {
    Eigen::Matrix2d A, B;
    A << u(rng), u(rng), u(rng), u(rng);
    B << u(rng), u(rng), u(rng), u(rng);
    const Eigen::Matrix2d cz = A * A.transpose() + 0.05 * Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d cf = 0.3 * (B * B.transpose()) + 0.05 * Eigen::Matrix2d::Identity();
    PathMapData d = StraightPath(100);
    d.features.push_back(Feature(50, 5, cf, 0, -1));
    const PathMapIndex map(d, PathIndexParams{});
    const SE2 x(40 + 3 * u(rng), 3 * u(rng), M_PI * u(rng));
    const Eigen::Vector2d fz = x.Inverse() * Eigen::Vector2d(50, 5) + 0.4 * Eigen::Vector2d(u(rng), u(rng));
    LandmarkObs z;
    z.x_body_m = fz.x();
    z.y_body_m = fz.y();
    z.cov_body = cz;
    const Eigen::Matrix2d S = x.rotation() * cz * x.rotation().transpose() + cf;
    const Eigen::Vector2d e = x * fz - Eigen::Vector2d(50, 5);
    const double d2 = e.dot(S.inverse() * e);
    MeasurementParams p;
    LandmarkScratch s;
    size_t na = 0;
    std::vector<Association> acc;
    const double l = LandmarkLogLikelihood(x, &z, 1, 1, map, p, &s, &na, &acc);
    if (d2 < p.gate_chi2) {
      REQUIRE(na == 1);
      REQUIRE(acc[0].d2 == Approx(d2).epsilon(1e-9));
      REQUIRE(l == Approx(-0.5 * d2).epsilon(1e-9));
    } else {
      REQUIRE(na == 0);
    }
  }
}
