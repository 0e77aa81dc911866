// The correlated-error models of the builder: the VO bias covariance (OU-integrated variance) and
// the AR(1) inflation of the filter's priors, each against its formula and a Monte Carlo run of
// the process it models.
#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/graph/builder.hpp"

using namespace maploc;
using namespace maploc::graph;

TEST_CASE("OU integrated variance has the right limits", "[graph][odom_model]") {
  const double sigma = 0.02, corr = 150.0;
  // L << corr: the bias is constant over the span, error sigma L.
  CHECK(OuIntegratedVariance(sigma, corr, 0.15) == Approx(std::pow(sigma * 0.15, 2)).epsilon(1e-3));
  // L >> corr: a random walk with diffusion 2 sigma^2 corr (the integral of the autocovariance).
  const double L = 1e6;
  CHECK(OuIntegratedVariance(sigma, corr, L) == Approx(2 * sigma * sigma * corr * L).epsilon(1e-3));
  // At L = corr: 2 sigma^2 corr^2 exp(-1).
  CHECK(OuIntegratedVariance(sigma, corr, corr) == Approx(2 * sigma * sigma * corr * corr * std::exp(-1.0)).epsilon(1e-12));
  CHECK(OuIntegratedVariance(0.0, corr, corr) == 0.0);
  // Continuity across the series switch at r = 1e-3.
  CHECK(OuIntegratedVariance(sigma, corr, corr * 0.999e-3) ==
        Approx(OuIntegratedVariance(sigma, corr, corr * 1.001e-3)).epsilon(5e-3));
}

TEST_CASE("OU integrated variance matches a simulated scale error", "[graph][odom_model]") {
  // The scenario's discretisation (modules/mcl/src/scenario.cpp): 1 m steps, e <- a e + sigma
  // sqrt(1 - a^2) n, a = exp(-1 / corr), distance error sum(e * 1 m). Stationary start.
  const double sigma = 0.02, corr = 150.0;
  const int steps = 150, runs = 4000;
  std::mt19937 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double a = std::exp(-1.0 / corr);
  double sum2 = 0.0;
  for (int r = 0; r < runs; ++r) {
    double e = sigma * n01(rng), err = 0.0;
    for (int k = 0; k < steps; ++k) {
      e = a * e + sigma * std::sqrt(1 - a * a) * n01(rng);
      err += e;
    }
    sum2 += err * err;
  }
  const double var_mc = sum2 / runs;
  // Sample variance of 4000 Gaussian draws: relative std sqrt(2/4000) = 2.2 %; 4.5 sigma = 10 %.
  CHECK(var_mc == Approx(OuIntegratedVariance(sigma, corr, steps)).epsilon(0.10));
}

TEST_CASE("Odometry bias covariance accumulates to the OU variance at the match span", "[graph][odom_model]") {
  BuilderParams p;
  p.odom_scale_bias_std = 0.02;
  p.odom_scale_bias_corr_m = 150.0;
  p.odom_heading_bias_std_rad_per_m = 0.017 * M_PI / 180.0;
  p.odom_heading_bias_corr_m = 100.0;
  p.min_odom_sigma_xy_m = 1e-3;  // 150 x 1e-6 m^2: 2e-5 of the OU variance
  p.min_odom_sigma_theta_rad = 1e-9;
  p.compute_covariances = true;
  p.window_keyframes = 0;
  p.solver.max_iterations = 3;
  SECTION("per-step formula") {
    // A step along x: the scale part is all along-track, proportional to the length.
    const Eigen::Matrix3d Q = OdometryBiasCovariance(SE2(2.0, 0.0, 0.0), p);
    const double q_s = OuIntegratedVariance(0.02, 150.0, 150.0) / 150.0;
    const double q_w = OuIntegratedVariance(p.odom_heading_bias_std_rad_per_m, 100.0, 100.0) / 100.0;
    CHECK(Q(0, 0) == Approx(q_s * 2.0));
    CHECK(Q(1, 1) == Approx(0.0).margin(1e-15));
    CHECK(Q(2, 2) == Approx(q_w * 2.0));
    // Rotated step: the same variance along the motion direction, none across it.
    const Eigen::Matrix3d R = OdometryBiasCovariance(SE2(0.6, 0.8, 0.0), p);
    const Eigen::Vector2d u(0.6, 0.8), v(-0.8, 0.6);
    CHECK(u.dot(R.topLeftCorner<2, 2>() * u) == Approx(q_s * 1.0));
    CHECK(v.dot(R.topLeftCorner<2, 2>() * v) == Approx(0.0).margin(1e-15));
    CHECK(OdometryBiasCovariance(SE2(0.0, 0.0, 0.1), p).isZero());
  }
  SECTION("a straight drive of one correlation length") {
    // 150 steps of 1 m, no priors (gauge on the first pose): the marginal of the last pose along
    // the track is the accumulated scale variance, which the model makes the OU variance at 150 m.
    GraphBuilder b(p);
    SE2 T;
    for (int k = 0; k <= 150; ++k) {
      OdometryIncrement o;
      o.utime = 1'000'000 + int64_t{k} * 100'000;
      o.set_T_prev_cur(k == 0 ? SE2() : SE2(1.0, 0.0, 0.0));
      T = T * o.T_prev_cur();
      o.T_odom_body = T;
      o.cov = 1e-14 * Eigen::Matrix3d::Identity();
      b.AddOdometry(o);
    }
    const Summary s = b.Optimize();
    REQUIRE(s.IsSolutionUsable());
    const Eigen::Matrix3d P = b.Smoothed().cov;
    CHECK(P(0, 0) == Approx(OuIntegratedVariance(0.02, 150.0, 150.0)).epsilon(1e-3));
    // Heading: 150 m of heading-rate bias at the rate matched at 100 m.
    const double q_w = OuIntegratedVariance(p.odom_heading_bias_std_rad_per_m, 100.0, 100.0) / 100.0;
    CHECK(P(2, 2) == Approx(q_w * 150.0).epsilon(1e-3));
  }
}

TEST_CASE("AR(1) prior inflation is the variance ratio of a correlated mean", "[graph][odom_model]") {
  CHECK(CorrelatedPriorInflation(1.0, 0.0) == 1.0);
  const double rho = std::exp(-1.0 / 5.0);
  CHECK(CorrelatedPriorInflation(1.0, 5.0) == Approx((1 + rho) / (1 - rho)));
  // Monte Carlo: the mean of N AR(1) samples (unit variance, correlation rho) has the variance
  // of N independent samples of variance (1 + rho) / (1 - rho), up to the finite-N term
  // -2 rho (1 - rho^N) / (N (1 - rho)^2) (2.5 % here).
  const int n = 200, runs = 3000;
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  double sum2 = 0;
  for (int r = 0; r < runs; ++r) {
    double x = n01(rng), mean = 0;
    for (int k = 0; k < n; ++k) {
      mean += x;
      x = rho * x + std::sqrt(1 - rho * rho) * n01(rng);
    }
    mean /= n;
    sum2 += mean * mean;
  }
  const double var_independent_equivalent = CorrelatedPriorInflation(1.0, 5.0) / n;
  // 3000 runs: relative std 2.6 %; 10 % covers 3.5 sigma plus the finite-N term.
  CHECK(sum2 / runs == Approx(var_independent_equivalent).epsilon(0.10));
}

TEST_CASE("Priors are subsampled to prior_interval_s", "[graph][odom_model]") {
  BuilderParams p;
  p.prior_interval_s = 1.0;
  p.prior_correlation_s = 2.0;
  GraphBuilder b(p);
  SE2 T;
  // 30 s at 10 Hz, 1 m per frame: every frame is a keyframe with a filter estimate.
  for (int k = 0; k < 300; ++k) {
    const int64_t utime = 1'000'000 + int64_t{k} * 100'000;
    OdometryIncrement o;
    o.utime = utime;
    o.set_T_prev_cur(k == 0 ? SE2() : SE2(1.0, 0.0, 0.0));
    T = T * o.T_prev_cur();
    o.T_odom_body = T;
    o.cov = 1e-4 * Eigen::Matrix3d::Identity();
    b.AddOdometry(o);
    GlobalPoseInput g;
    g.utime = utime;
    g.T_map_body = T;
    g.cov = Eigen::Vector3d(1.0, 1.0, 0.01).asDiagonal();
    g.valid = true;
    b.AddGlobalPose(g);
  }
  // One prior per second: 30, the rest (9 of every 10) skipped.
  CHECK(b.counters().priors_added == 30);
  CHECK(b.counters().priors_subsampled == 270);
  // Their information is that of one estimate inflated by (1 + rho) / (1 - rho), rho = e^-0.5.
  const double infl = CorrelatedPriorInflation(1.0, 2.0);
  int priors = 0;
  for (const Edge& e : b.graph().edges()) {
    if (e.type != EdgeType::kPosePrior) continue;
    ++priors;
    if (priors == 1) continue;  // the first has no predecessor
    CHECK(e.information(0, 0) == Approx(1.0 / (p.prior_cov_inflation * infl)));
  }
  CHECK(priors == 30);
}
