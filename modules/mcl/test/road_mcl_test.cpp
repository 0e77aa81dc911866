// Tests of paper A's road-constrained MCL core: resampling and weights against hand-computed
// cases, GGD moments (eqs. 7-8) by sampling, chamfer costs, convergence, the off-road path, the
// mutual check and bad inputs.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "maploc/common/se2.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/mcl/sampling.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {

// An L-shaped road: y = 0 for x in [0, 200], then x = 200 for y in [0, 200].
float DistToL(double x, double y) {
  const double cx = std::clamp(x, 0.0, 200.0);
  const double d1 = std::hypot(x - cx, y);
  const double cy = std::clamp(y, 0.0, 200.0);
  const double d2 = std::hypot(x - 200.0, y - cy);
  return static_cast<float>(std::min(d1, d2));
}
OwnedRoadField MakeLField() {
  return OwnedRoadField::FromFunction(
      -100.0, -100.0, 0.5, 801, 801, DistToL, [](double x, double y) {
        const double cx = std::clamp(x, 0.0, 200.0);
        const double cy = std::clamp(y, 0.0, 200.0);
        return std::hypot(x - cx, y) <= std::hypot(x - 200.0, y - cy) ? 0.0 : M_PI / 2;
      });
}

// Ground-truth drive along the L at 1 m per step: 200 steps east, a 90 deg left turn, north.
std::vector<SE2> LDrive(int steps_after_turn) {
  std::vector<SE2> poses;
  for (int i = 0; i <= 200; ++i) poses.emplace_back(i, 0.0, 0.0);
  for (int i = 1; i <= steps_after_turn; ++i) poses.emplace_back(200.0, i, M_PI / 2);
  return poses;
}

FilterInput VoStep(const SE2& a, const SE2& b, std::mt19937_64& rng, double frac, int64_t t) {
  std::normal_distribution<double> n(0.0, 1.0);
  const SE2 d = Between(a, b);
  const double len = std::hypot(d.x, d.y);
  FilterInput in;
  in.utime = t;
  in.has_vo = true;
  in.vo.utime = t;
  in.vo.dx = d.x * (1.0 + frac * n(rng));
  in.vo.dy = d.y + frac * len * n(rng);
  in.vo.dheading = d.theta + 0.0002 * n(rng);
  return in;
}

PlaceMatch Place(double x, double y, double heading, bool on_road = true) {
  PlaceMatch p;
  p.node_id = 1;
  p.x = x;
  p.y = y;
  p.heading_rad = heading;
  p.probability = 0.9f;
  p.confident = true;
  p.on_road = on_road;
  return p;
}

}  // namespace

TEST_CASE("low-variance resampling matches hand-computed pointers", "[mcl]") {
  std::vector<int> idx;
  // Pointers r + m/N with N = 4: u = 0.5 -> r = 0.125: 0.125 0.375 0.625 0.875 against the
  // cumulative sums 0.1 0.3 0.6 1.0 -> sources 1 2 3 3.
  LowVarianceResample({0.1f, 0.2f, 0.3f, 0.4f}, 0.5, &idx);
  REQUIRE(idx == std::vector<int>{1, 2, 3, 3});
  // u = 0: pointers 0 0.25 0.5 0.75 against 0.5 0.75 1.0 1.0 -> 0 0 1 2; a zero weight is never drawn.
  LowVarianceResample({0.5f, 0.25f, 0.25f, 0.0f}, 0.0, &idx);
  REQUIRE(idx == std::vector<int>{0, 0, 1, 2});
  // Uniform weights keep every particle exactly once, whatever the offset.
  LowVarianceResample({0.25f, 0.25f, 0.25f, 0.25f}, 0.99, &idx);
  REQUIRE(idx == std::vector<int>{0, 1, 2, 3});
}

TEST_CASE("effective sample size and log-weight normalisation", "[mcl]") {
  REQUIRE(EffectiveSampleSize({0.25f, 0.25f, 0.25f, 0.25f}) == Approx(4.0));
  REQUIRE(EffectiveSampleSize({1.0f, 0.0f, 0.0f}) == Approx(1.0));
  std::vector<float> w;
  REQUIRE(NormaliseLogWeights({0.0, std::log(2.0), 0.0}, &w));
  REQUIRE(w[0] == Approx(0.25));
  REQUIRE(w[1] == Approx(0.5));
  // Large log-weights must not overflow (max subtracted).
  REQUIRE(NormaliseLogWeights({1000.0, 1000.0}, &w));
  REQUIRE(w[0] == Approx(0.5));
  const double inf = std::numeric_limits<double>::infinity();
  REQUIRE_FALSE(NormaliseLogWeights({-inf, std::nan("")}, &w));
  REQUIRE(w[0] == Approx(0.5));
}

TEST_CASE("GGD moments by sampling agree with eqs 7-8", "[mcl]") {
  const double es = 1.5, ds = 0.04;
  const Eigen::Vector2d ex(2.0, 0.5);
  Eigen::Matrix2d sx;
  sx << 0.01, 0.0, 0.0, 0.04;
  const Eigen::Vector2d ey = GgdMean(es, ds, ex);
  const Eigen::Matrix2d cy = GgdCovariance(es, ds, ex, sx);
  // Eq. 8 written out for each component.
  for (int j = 0; j < 2; ++j)
    REQUIRE(cy(j, j) == Approx(sx(j, j) * es * es + ds * ex(j) * ex(j) + ds * sx(j, j)));
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const int kN = 200000;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Matrix2d sum2 = Eigen::Matrix2d::Zero();
  for (int i = 0; i < kN; ++i) {
    const double s = es + std::sqrt(ds) * n(rng);
    const Eigen::Vector2d x(ex(0) + std::sqrt(sx(0, 0)) * n(rng), ex(1) + std::sqrt(sx(1, 1)) * n(rng));
    const Eigen::Vector2d y = s * x;
    sum += y;
    sum2 += y * y.transpose();
  }
  const Eigen::Vector2d mean = sum / kN;
  const Eigen::Matrix2d cov = sum2 / kN - mean * mean.transpose();
  for (int j = 0; j < 2; ++j) {
    // 5 standard errors: SE(mean) = sqrt(var / N); SE(var) <= var sqrt((kurtosis - 1) / N) with
    // the kurtosis of a product of Gaussians < 9 here.
    REQUIRE(std::abs(mean(j) - ey(j)) < 5.0 * std::sqrt(cy(j, j) / kN));
    REQUIRE(std::abs(cov(j, j) - cy(j, j)) < 5.0 * cy(j, j) * std::sqrt(8.0 / kN));
  }
  REQUIRE(std::abs(cov(0, 1) - cy(0, 1)) < 5.0 * std::sqrt(cy(0, 0) * cy(1, 1) * 8.0 / kN));
}

TEST_CASE("chamfer costs and weights of two hand-placed particles", "[mcl]") {
  // Straight road y = 0: DT = |y| exactly on the grid, and bilinear is exact between cells of
  // the same sign of y.
  OwnedRoadField road = OwnedRoadField::FromFunction(
      -50, -50, 0.5, 201, 201, [](double, double y) { return static_cast<float>(std::abs(y)); },
      [](double, double) { return 0.0; });
  RoadMclParams p;
  p.num_particles = 10;
  p.chamfer_sigma_m = 1.0;
  RoadMcl mcl(p, road.field);
  // Particle A 2 m left of the road heading east; particle B on the road heading north.
  mcl.SetParticles({{0.0f, 2.0f, 0.0f, 1.0f, 0.5f}, {0.0f, 0.0f, float(M_PI / 2), 1.0f, 0.5f}});
  mcl.SetWindow({{-2.0f, 0.0f}, {-1.0f, 0.0f}, {0.0f, 0.0f}});  // 2 m of straight driving
  std::vector<float> c;
  mcl.ComputeChamferCosts(&c);
  REQUIRE(c[0] == Approx(2.0).margin(1e-5));        // all three points at |y| = 2
  REQUIRE(c[1] == Approx((2 + 1 + 0) / 3.0).margin(1e-5));  // points at y = -2, -1, 0
  REQUIRE_FALSE(mcl.MeasurementUpdate());  // ESS 1.42 > 0.5 * 2: no resampling
  // w ~ exp(-C^2 / 2): w_A / w_B = exp(-(4 - 1) / 2).
  REQUIRE(mcl.weights()[0] / mcl.weights()[1] == Approx(std::exp(-1.5)).epsilon(1e-4));
  REQUIRE(mcl.weights()[0] + mcl.weights()[1] == Approx(1.0));
}

TEST_CASE("truncation and out-of-grid points cost tau", "[mcl]") {
  OwnedRoadField road = OwnedRoadField::FromFunction(
      0, 0, 1.0, 50, 50, [](double, double y) { return static_cast<float>(std::abs(y)); },
      [](double, double) { return 0.0; });
  RoadMclParams p;
  p.chamfer_tau_m = 15.0;
  RoadMcl mcl(p, road.field);
  mcl.SetParticles({{10.0f, 40.0f, 0.0f, 1.0f, 1.0f}, {-500.0f, 0.0f, 0.0f, 1.0f, 1.0f}});
  mcl.SetWindow({{0.0f, 0.0f}});
  std::vector<float> c;
  mcl.ComputeChamferCosts(&c);
  REQUIRE(c[0] == Approx(15.0));  // DT = 40 truncated
  REQUIRE(c[1] == Approx(15.0));  // outside the grid
}

TEST_CASE("stereo MCL converges on an L-shaped road from a place match", "[mcl]") {
  OwnedRoadField road = MakeLField();
  RoadMclParams p;
  p.num_particles = 1000;
  p.seed = 3;
  // The road's shape alone after one match: OK from the cloud (by default OK also waits for a
  // second match, road_mcl_extensions_test.cpp).
  p.ok_needs_second_place = false;
  RoadMcl mcl(p, road.field);
  std::mt19937_64 rng(11);
  const std::vector<SE2> gt = LDrive(100);
  // The place is 8 m off the true start (about one init sigma), driving direction known.
  FilterInput first;
  first.utime = 0;
  first.has_place = true;
  first.place = Place(8.0, 3.0, 0.0);
  FilterOutput out = mcl.Update(first);
  REQUIRE(out.state != FilterState::kNotInitialized);
  for (size_t i = 1; i < gt.size(); ++i) out = mcl.Update(VoStep(gt[i - 1], gt[i], rng, 0.02, i * 100000));
  // After the corner the along-track error is observable: bound = cross-track accuracy of the
  // second leg (~ sigma_c = 1 m) + 2 % VO drift over the 100 m since the corner (2 m) + margin.
  const double err = std::hypot(out.x - gt.back().x, out.y - gt.back().y);
  INFO("final error " << err << " state " << FilterStateName(out.state));
  REQUIRE(err < 4.0);
  REQUIRE(std::abs(WrapAngle(out.heading_rad - gt.back().theta)) < 0.1);
  REQUIRE(out.state == FilterState::kOk);
  REQUIRE(out.counters.measurement_updates > 0);
}

TEST_CASE("off-road: no map update, VO alone carries the estimate", "[mcl]") {
  OwnedRoadField road = MakeLField();
  RoadMclParams p;
  p.num_particles = 500;
  RoadMcl mcl(p, road.field);
  std::mt19937_64 rng(5);
  FilterInput in;
  in.has_place = true;
  in.place = Place(0.0, 0.0, 0.0);
  mcl.Update(in);
  std::vector<SE2> gt = LDrive(0);
  FilterOutput out;
  for (int i = 1; i <= 60; ++i) out = mcl.Update(VoStep(gt[i - 1], gt[i], rng, 0.0, i));
  const int64_t updates_before = out.counters.measurement_updates;
  const double x_before = out.x, y_before = out.y;
  // Leave the road: drive 30 m straight north (perpendicular to the road) with an off-road label.
  SE2 a(60, 0, M_PI / 2);
  for (int i = 0; i < 30; ++i) {
    const SE2 b = a * SE2(1.0, 0.0, 0.0);
    FilterInput s = VoStep(a, b, rng, 0.0, 100 + i);
    if (i == 0) {
      s.has_place = true;
      s.place = Place(60.0, 0.0, M_PI / 2, /*on_road=*/false);
    }
    if (i == 0) {  // the vehicle turned left on the spot before leaving
      s.vo.dheading = M_PI / 2 - 0.0;
    }
    out = mcl.Update(s);
    a = b;
  }
  REQUIRE(out.state == FilterState::kOffRoad);
  REQUIRE_FALSE(out.on_road);
  REQUIRE(out.counters.measurement_updates == updates_before);
  // The estimate moved ~30 m north by VO alone (a road-constrained update would pull it back).
  REQUIRE(out.y - y_before == Approx(30.0).margin(3.0));
  REQUIRE(std::abs(out.x - x_before) < 3.0);
}

TEST_CASE("mutual check re-initialises after n consecutive disagreeing places", "[mcl]") {
  OwnedRoadField road = MakeLField();
  RoadMclParams p;
  p.num_particles = 500;
  p.mutual_check_eps_m = 25.0;
  p.mutual_check_count = 3;
  p.hypothesis_particles = 0;  // the mutual check is the re-initialisation without place hypotheses
  RoadMcl mcl(p, road.field);
  std::mt19937_64 rng(9);
  FilterInput in;
  in.has_place = true;
  in.place = Place(0.0, 0.0, 0.0);
  mcl.Update(in);
  std::vector<SE2> gt = LDrive(150);
  FilterOutput out;
  size_t i = 1;
  for (; i <= 60; ++i) out = mcl.Update(VoStep(gt[i - 1], gt[i], rng, 0.0, i));
  REQUIRE(out.reinit_count == 0);
  // Two far places, then one agreeing: the counter resets, no re-init.
  for (int k = 0; k < 3; ++k, ++i) {
    FilterInput s = VoStep(gt[i - 1], gt[i], rng, 0.0, i);
    s.has_place = true;
    s.place = k < 2 ? Place(200.0, 120.0, M_PI / 2) : Place(gt[i].x, gt[i].y, 0.0);
    out = mcl.Update(s);
  }
  REQUIRE(out.reinit_count == 0);
  // Three far places that jump around (aliasing: 110 m apart after 1 m of driving): no re-init.
  for (int k = 0; k < 3; ++k, ++i) {
    FilterInput s = VoStep(gt[i - 1], gt[i], rng, 0.0, i);
    s.has_place = true;
    s.place = k % 2 == 0 ? Place(200.0, 120.0, M_PI / 2) : Place(200.0, 10.0, M_PI / 2);
    out = mcl.Update(s);
  }
  REQUIRE(out.reinit_count == 0);
  {  // one agreeing match resets the count
    FilterInput s = VoStep(gt[i - 1], gt[i], rng, 0.0, i);
    s.has_place = true;
    s.place = Place(gt[i].x, gt[i].y, 0.0);
    out = mcl.Update(s);
    ++i;
  }
  // Three consecutive far places (kidnapping to the second leg): re-init at the third.
  for (int k = 0; k < 3; ++k, ++i) {
    FilterInput s = VoStep(gt[i - 1], gt[i], rng, 0.0, i);
    s.has_place = true;
    s.place = Place(200.0, 120.0, M_PI / 2);
    out = mcl.Update(s);
    if (k < 2) REQUIRE(out.reinit_count == 0);
  }
  REQUIRE(out.reinit_count == 1);
  REQUIRE(out.state == FilterState::kReinit);
  REQUIRE(out.counters.reinits == 1);
  // New cloud on the second leg within 3 init sigmas of the place, heading along the road.
  REQUIRE(std::hypot(out.x - 200.0, out.y - 120.0) < 3.0 * p.init_sigma_m);
  REQUIRE(std::abs(WrapAngle(out.heading_rad - M_PI / 2)) < 0.3);
}

TEST_CASE("NaN and out-of-map inputs are counted and never crash", "[mcl]") {
  OwnedRoadField road = MakeLField();
  RoadMclParams p;
  p.num_particles = 200;
  RoadMcl mcl(p, road.field);
  FilterInput bad;
  bad.has_vo = true;
  bad.vo.dx = std::nan("");
  bad.has_place = true;
  bad.place = Place(std::nan(""), 0.0, 0.0);
  FilterOutput out = mcl.Update(bad);
  REQUIRE(out.state == FilterState::kNotInitialized);
  REQUIRE(out.counters.vo_rejected == 1);
  REQUIRE(out.counters.place_rejected == 1);
  // A confident place far outside the map: counted, still not initialised.
  FilterInput far;
  far.has_place = true;
  far.place = Place(1e6, -1e6, 0.0);
  out = mcl.Update(far);
  REQUIRE(out.state == FilterState::kNotInitialized);
  REQUIRE(out.counters.out_of_map >= 1);
  // Absurd and infinite increments after initialisation are rejected, the filter stays finite.
  FilterInput ok;
  ok.has_place = true;
  ok.place = Place(10.0, 0.0, 0.0);
  mcl.Update(ok);
  FilterInput huge;
  huge.has_vo = true;
  huge.vo.dx = 1e9;
  out = mcl.Update(huge);
  huge.vo.dx = std::numeric_limits<double>::infinity();
  out = mcl.Update(huge);
  REQUIRE(out.counters.vo_rejected == 3);
  REQUIRE(std::isfinite(out.x));
  REQUIRE(std::isfinite(out.y));
  FilterInput lost;
  lost.has_vo = true;
  lost.vo.status = OdometryStatus::kLost;
  out = mcl.Update(lost);
  REQUIRE(out.counters.vo_lost == 1);
}

namespace {
// Reads `yaml` into *p through the config archive, strictly (unknown keys throw).
void ReadYaml(const std::string& yaml, RoadMclParams* p) {
  const runtime::ConfigNode node = runtime::ConfigNode::FromString(yaml, "test");
  runtime::ReadParams(node, p);
  node.CheckAllUsed();
}
}  // namespace

TEST_CASE("parameters are read strictly", "[mcl]") {
  RoadMclParams p;
  ReadYaml("num_particles: 300\nscale_model: ugd\n", &p);
  REQUIRE(p.num_particles == 300);
  REQUIRE(p.scale_model == ScaleModel::kUgd);
  REQUIRE_THROWS_WITH(ReadYaml("num_particle: 3\n", &p), Catch::Contains("did you mean 'num_particles'"));
  REQUIRE_THROWS_WITH(ReadYaml("chamfer_tau_m: abc\n", &p), Catch::Contains("chamfer_tau_m"));
  REQUIRE_THROWS(ReadYaml("num_particles: -5\n", &p));
  RoadMclParams q;  // p holds the rejected value: a failed read leaves the struct part-written
  REQUIRE_THROWS_WITH(ReadYaml("scale_model: gdd\n", &q), Catch::Contains("did you mean 'ggd'"));
}

TEST_CASE("chamfer_sigma_m and every other field is reachable from the config", "[mcl]") {
  RoadMclParams p;
  ReadYaml("chamfer_sigma_m: 2.5\ninit_on_road_cell_factor: 0.5\nseed: 9\n", &p);
  REQUIRE(p.chamfer_sigma_m == 2.5);
  REQUIRE(p.init_on_road_cell_factor == 0.5);
  REQUIRE(p.seed == 9u);
  std::string err;
  p.ugd_low = 3.0;  // above ugd_high: a cross-field condition
  REQUIRE_FALSE(p.Validate(&err));
  REQUIRE_THAT(err, Catch::Contains("ugd_high"));
}

TEST_CASE("preset paper_a turns the extensions off; keys next to it override it", "[mcl]") {
  RoadMclParams p;
  ReadYaml("preset: paper_a\nplace_inject_fraction: 0.1\n", &p);
  REQUIRE(p.place_sigma_m == 0.0);
  REQUIRE(p.heading_bias_std_rad_per_m == 0.0);
  REQUIRE(p.place_inject_fraction == 0.1);
  REQUIRE(p.window_length_m == RoadMclParams{}.window_length_m);
  REQUIRE_THROWS_WITH(ReadYaml("preset: paper_b\n", &p), Catch::Contains("paper_a"));
}
