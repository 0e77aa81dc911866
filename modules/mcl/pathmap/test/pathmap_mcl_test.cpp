#include <cmath>
#include <limits>
#include <memory>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/pathmap_mcl.hpp"
#include "maploc/mcl/pathmap/synthetic.hpp"

using namespace maploc::pathmap;
using maploc::SE2;

namespace {

struct RunErrors {
  std::vector<double> position_m;  // per step, NaN before a valid estimate
  std::vector<double> lateral_m;   // signed, left of the truth
  std::vector<double> along_m;
  std::vector<double> heading_rad;
};

RunErrors Run(PathMapMcl* f, const SyntheticWorld& w, size_t steps = 0) {
  RunErrors e;
  if (steps == 0) steps = w.odometry.size();
  for (size_t k = 0; k < steps; ++k) {
    const auto& z = w.landmarks[k];
    const PathMapEstimate& est = f->Step(w.odometry[k], z.data(), z.size());
    const SE2& t = w.truth[k + 1];
    if (!est.valid) {
      e.position_m.push_back(std::nan(""));
      continue;
    }
    const SE2 d = maploc::Between(t, est.T_map_body);
    e.position_m.push_back(std::hypot(d.x, d.y));
    e.along_m.push_back(d.x);
    e.lateral_m.push_back(d.y);
    e.heading_rad.push_back(d.theta);
  }
  return e;
}

double MeanOf(const std::vector<double>& v, size_t from) {
  double s = 0;
  size_t n = 0;
  for (size_t i = from; i < v.size(); ++i) s += std::abs(v[i]), ++n;
  return n ? s / n : std::nan("");
}
double MaxOf(const std::vector<double>& v, size_t from) {
  double m = 0;
  for (size_t i = from; i < v.size(); ++i) m = std::max(m, std::abs(v[i]));
  return m;
}

std::shared_ptr<const PathMapIndex> Index(const SyntheticWorld& w) {
  return std::make_shared<const PathMapIndex>(w.map, PathIndexParams{});
}

}  // namespace

TEST_CASE("Filter parameters are validated at construction", "[pathmap][mcl]") {
  const SyntheticWorld w = MakeSyntheticWorld(SyntheticParams{});
  PathMapMclParams p;
  std::string err;
  REQUIRE(p.Validate(&err));
  p.num_particles = 0;
  REQUIRE_THROWS_AS(PathMapMcl(p, Index(w)), maploc::Error);
  p = PathMapMclParams{};
  p.update_distance_m = 0.1;  // below the keyframe distance
  REQUIRE_FALSE(p.Validate(&err));
  REQUIRE(err.find("update_distance_m") != std::string::npos);
  p = PathMapMclParams{};
  p.measurement.gate_chi2 = -1;
  REQUIRE_THROWS_AS(PathMapMcl(p, Index(w)), maploc::Error);
  REQUIRE_THROWS_AS(PathMapMcl(PathMapMclParams{}, nullptr), maploc::Error);
}

TEST_CASE("GNSS initialization samples the fix covariance and takes the path heading", "[pathmap][mcl][init]") {
  SyntheticParams sp;
  sp.curved = true;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  PathMapMclParams p;
  p.num_particles = 4000;
  PathMapMcl f(p, Index(w));
  REQUIRE(f.state() == FilterState::kNotInitialized);
  GnssPrior g;
  g.x = w.truth[50].x;
  g.y = w.truth[50].y;
  g.cov << 4.0, 1.0, 1.0, 2.0;
  REQUIRE(f.InitFromGnss(g));
  REQUIRE(f.state() == FilterState::kOk);
  const double n = p.num_particles;
  double mx = 0, my = 0;
  for (const auto& q : f.particles()) mx += q.x / n, my += q.y / n;
  double cxx = 0, cxy = 0, cyy = 0, ch = 0;
  for (const auto& q : f.particles()) {
    cxx += (q.x - mx) * (q.x - mx) / n;
    cxy += (q.x - mx) * (q.y - my) / n;
    cyy += (q.y - my) * (q.y - my) / n;
    ch += std::abs(maploc::WrapAngle(q.theta - w.truth[50].theta)) / n;
  }
  // Mean within 5 standard errors; variances within 5 relative standard errors sqrt(2/n).
  REQUIRE(std::abs(mx - g.x) < 5 * std::sqrt(4.0 / n));
  REQUIRE(std::abs(my - g.y) < 5 * std::sqrt(2.0 / n));
  const double rel = 5 * std::sqrt(2.0 / n);
  REQUIRE(cxx == Approx(4.0).epsilon(rel));
  REQUIRE(cyy == Approx(2.0).epsilon(rel));
  REQUIRE(cxy == Approx(1.0).margin(5 * std::sqrt((4.0 * 2.0 + 1.0) / n)));
  // Headings: the segment direction near the fix (a few m along a curve of radius >= 40 m
  // turns < 10 deg) plus 5 deg noise, so the mean absolute error stays well below 10 deg.
  REQUIRE(ch < 10.0 * M_PI / 180.0);
  // A bad prior is rejected and counted, the filter keeps its state.
  GnssPrior bad = g;
  bad.x = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_FALSE(f.InitFromGnss(bad));
  bad = g;
  bad.cov << 1, 2, 2, 1;  // not positive definite
  REQUIRE_FALSE(f.InitFromGnss(bad));
  REQUIRE(f.counters().bad_gnss == 2);
}

TEST_CASE("Uniform initialization spreads the particles along the Path-Map", "[pathmap][mcl][init]") {
  SyntheticParams sp;
  sp.length_m = 400;
  const SyntheticWorld w = MakeSyntheticWorld(sp);  // straight along +x
  PathMapMclParams p;
  p.num_particles = 4000;
  PathMapMcl f(p, Index(w));
  f.InitUniform();
  const double n = p.num_particles;
  double first_half = 0, lat2 = 0;
  for (const auto& q : f.particles()) {
    first_half += (q.x < 200.0) / n;
    lat2 += q.y * q.y / n;
    REQUIRE(q.x >= -4 * p.init_heading_std_deg);  // on the path's extent (lateral noise only)
    REQUIRE(q.x <= 404.0);
  }
  REQUIRE(std::abs(first_half - 0.5) < 5 * std::sqrt(0.25 / n));
  REQUIRE(std::sqrt(lat2) == Approx(p.init_lateral_std_m).epsilon(5 * std::sqrt(0.5 / n)));
  REQUIRE(f.estimate().ess == 0.0);  // no update yet
}

TEST_CASE("Converges on a straight path with landmarks from a GNSS fix", "[pathmap][mcl][convergence]") {
  SyntheticParams sp;
  sp.length_m = 300;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  PathMapMclParams p;
  p.num_particles = 1000;
  PathMapMcl f(p, Index(w));
  GnssPrior g;
  g.x = w.truth[0].x + 3.0;  // 3 m off the truth, stated 5 m std
  g.y = w.truth[0].y - 2.0;
  g.cov = Eigen::Matrix2d::Identity() * 25.0;
  REQUIRE(f.InitFromGnss(g));
  const RunErrors e = Run(&f, w);
  // Each update sees ~3 features within 25 m, each with landmark + map noise
  // sigma = sqrt(0.2^2 + 0.2^2) = 0.28 m; 3 sigma of one feature bounds the tracked error.
  const double sigma = std::hypot(sp.landmark_sigma_m, sp.feature_map_sigma_m);
  const size_t half = e.position_m.size() / 2;
  CHECK(MeanOf(e.position_m, half) < 3 * sigma);
  CHECK(MaxOf(e.position_m, half) < 6 * sigma);
  CHECK(MeanOf(e.heading_rad, half) < 2.0 * M_PI / 180.0);
  REQUIRE(f.counters().landmark_updates > 100);
  REQUIRE(f.counters().out_of_map == 0);
}

TEST_CASE("Converges on a curved path from uniform initialization", "[pathmap][mcl][convergence]") {
  SyntheticParams sp;
  sp.curved = true;
  sp.length_m = 600;
  sp.lateral_offset_m = 1.0;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  PathMapMclParams p;
  p.num_particles = 2000;
  PathMapMcl f(p, Index(w));
  f.InitUniform();
  const RunErrors e = Run(&f, w);
  // Once converged (after 200 m) the same landmark bound as on the straight path applies, the
  // 1 m lane offset is observed by the landmarks (the path terms pull towards the centre-line
  // with sigma 1.5 m vs. landmarks 0.28 m, a bias of at most 1 * 0.28^2 / 1.5^2 ~ 0.04 m).
  const double sigma = std::hypot(sp.landmark_sigma_m, sp.feature_map_sigma_m);
  CHECK(MeanOf(e.position_m, 200) < 3 * sigma);
  CHECK(MaxOf(e.position_m, 200) < 6 * sigma);
}

TEST_CASE("Path terms alone hold the lateral error on a curved path", "[pathmap][mcl][convergence]") {
  SyntheticParams sp;
  sp.curved = true;
  sp.length_m = 500;
  sp.feature_spacing_m = 0;  // no features: eq. 7 and eq. 8 only
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  PathMapMclParams p;
  p.num_particles = 1000;
  PathMapMcl f(p, Index(w));
  GnssPrior g;
  g.x = w.truth[0].x;
  g.y = w.truth[0].y;
  g.cov = Eigen::Matrix2d::Identity() * 4.0;
  REQUIRE(f.InitFromGnss(g));
  const RunErrors e = Run(&f, w);
  // The vehicle is on the centre-line: the lateral error is bounded by the path sigma (1.5 m,
  // 3 sigma = 4.5 m at any step, 1.5 m on average). Along-track the path only helps through
  // curvature; without it the odometry drift alone would reach 3 * 0.02 * 500 = 30 m, the bound.
  CHECK(MeanOf(e.lateral_m, 50) < p.measurement.path_sigma_m);
  CHECK(MaxOf(e.lateral_m, 50) < 3 * p.measurement.path_sigma_m);
  CHECK(MaxOf(e.along_m, 0) < 3 * sp.odom_trans_sigma_per_m * sp.length_m);
}

TEST_CASE("NaN and out-of-map inputs are counted and never crash", "[pathmap][mcl][robustness]") {
  const SyntheticWorld w = MakeSyntheticWorld(SyntheticParams{});
  PathMapMclParams p;
  p.num_particles = 300;
  PathMapMcl f(p, Index(w));
  // Before initialization: counted, estimate invalid.
  REQUIRE_FALSE(f.Step(w.odometry[0], nullptr, 0).valid);
  REQUIRE(f.counters().not_initialized == 1);
  GnssPrior g;
  g.x = w.truth[1].x;
  g.y = w.truth[1].y;
  REQUIRE(f.InitFromGnss(g));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  OdometryStep bad;
  bad.delta.x = nan;
  f.Step(bad, nullptr, 0);
  REQUIRE(f.counters().bad_odometry == 1);
  OdometryStep badcov = w.odometry[1];
  badcov.cov(0, 0) = nan;
  f.Step(badcov, nullptr, 0);
  REQUIRE(f.counters().bad_covariance == 1);
  LandmarkObs z[2];
  z[0].x_body_m = nan;
  z[1].cov_body.setZero();
  f.Step(w.odometry[2], z, 2);
  REQUIRE(f.counters().bad_landmarks == 2);
  REQUIRE(f.estimate().valid);
  REQUIRE(std::isfinite(f.estimate().T_map_body.x));
  // Kidnapped 2 km off the map: every particle out of reach, weights stay finite.
  g.x += 2000.0;
  REQUIRE(f.InitFromGnss(g));
  for (size_t k = 3; k < 20; ++k) f.Step(w.odometry[k], w.landmarks[k].data(), w.landmarks[k].size());
  REQUIRE(f.counters().out_of_map >= 17);
  REQUIRE(f.counters().weight_collapse == 0);
  REQUIRE(std::isfinite(f.estimate().T_map_body.x));
  REQUIRE(f.estimate().path_distance_m == -1.0);
}

TEST_CASE("Same seed and input give the same estimate", "[pathmap][mcl]") {
  SyntheticParams sp;
  sp.length_m = 120;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  PathMapMclParams p;
  p.num_particles = 200;
  auto run = [&]() {
    PathMapMcl f(p, Index(w));
    f.InitUniform();
    Run(&f, w);
    return f.estimate().T_map_body;
  };
  const SE2 a = run(), b = run();
  REQUIRE(a.x == b.x);
  REQUIRE(a.y == b.y);
  REQUIRE(a.theta == b.theta);
}
