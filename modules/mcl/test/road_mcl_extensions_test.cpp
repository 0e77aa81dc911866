// Tests of the two extensions of paper A's filter (road_mcl.hpp): place anchors in the window
// likelihood and the per-particle VO heading-rate bias. Each runs the same drive with the
// extension on and off; the bounds come from the drive's geometry and its error model.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "maploc/common/se2.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "straight_road.hpp"
#include "maploc/runtime/params.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {

// A straight east-west road y = 0, 1.2 km long (straight_road.hpp).
OwnedRoadField StraightRoad() { return test::StraightRoadField(2400); }

PlaceMatch PlaceAt(double x, double y) {
  PlaceMatch p;
  p.node_id = 1;
  p.x = x;
  p.y = y;
  p.heading_rad = 0.0;
  p.probability = 0.9;
  p.confident = true;
  return p;
}

// Drives `metres` east at 1 m per step along y = 0. The VO over-reports forward motion by
// `scale_bias` and turns by `heading_rate_bias` [rad/m] it never made. A place match at the
// true position (+- 1 m, uniform) every `place_every` steps; with `initialise` a first one at
// the start initialises (else the particles must already be set).
FilterOutput DriveEast(RoadMcl* mcl, int metres, double scale_bias, double heading_rate_bias,
                       int place_every, bool initialise = true) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  FilterOutput out;
  if (initialise) {
    FilterInput first;
    first.has_place = true;
    first.place = PlaceAt(0.0, 0.0);
    out = mcl->Update(first);
  }
  for (int i = 1; i <= metres; ++i) {
    FilterInput in;
    in.utime = i * 100000;
    in.has_vo = true;
    in.vo.utime = in.utime;
    in.vo.dx = 1.0 + scale_bias;
    in.vo.dheading = heading_rate_bias * 1.0;
    if (place_every > 0 && i % place_every == 0) {
      in.has_place = true;
      in.place = PlaceAt(i + u(rng), u(rng));
    }
    out = mcl->Update(in);
  }
  return out;
}


// Sets the cloud, applies one confident match at (12, 0) labelled off-road (the off-road place
// update: no chamfer) and returns the cloud after it.
std::vector<ParticlePose> AfterOffRoadPlace(RoadMcl* mcl, const std::vector<ParticlePose>& cloud) {
  mcl->SetParticles(cloud);
  FilterInput in;
  in.utime = 100000;
  in.has_place = true;
  in.place = PlaceAt(12.0, 0.0);
  in.place.on_road = false;
  mcl->Update(in);
  std::vector<ParticlePose> out;
  mcl->GetParticles(cloud.size(), &out);
  return out;
}

}  // namespace

TEST_CASE("place anchors remove the along-track drift of a biased VO on a straight road", "[mcl]") {
  // 5 % VO scale bias over 300 m: the road cannot observe the along-track error, so without
  // anchors it is the bias not absorbed by the stereo scale prior (sigma 2 %): ~ 15 m.
  // Anchors every 10 m (1 m noise, sigma_p 3 m) pin each past pose: the error is bounded by
  // the anchor noise and the spacing, a few metres at most.
  OwnedRoadField road = StraightRoad();
  RoadMclParams p;
  p.num_particles = 1000;
  p.seed = 5;
  p.place_anchor_spacing_m = 5.0;
  RoadMcl with(p, road.field);
  const FilterOutput a = DriveEast(&with, 300, 0.05, 0.0, 10);
  p.place_sigma_m = 0.0;  // pure paper A
  p.place_inject_fraction = 0.0;
  RoadMcl without(p, road.field);
  const FilterOutput b = DriveEast(&without, 300, 0.05, 0.0, 10);
  const double err_with = std::hypot(a.x - 300.0, a.y), err_without = std::hypot(b.x - 300.0, b.y);
  INFO("with anchors " << err_with << " m, without " << err_without << " m");
  REQUIRE(err_with < 3.0);
  REQUIRE(err_without > 8.0);
  REQUIRE(a.counters.reinits == 0);
}

TEST_CASE("the heading-rate bias un-bends a curved VO window on a straight road", "[mcl]") {
  // VO turns 4e-4 rad/m (1.3 sigma of the OU prior) it never made. Over a 200 m window the
  // measured path bends by 0.08 rad; a rigid window fits the chord, so the current heading is off
  // by about half the bend, 0.04 rad. With the bias estimated, the heading comes back to the
  // diffusion level (0.2 deg/sqrt(m) between updates, ~0.01 rad).
  OwnedRoadField road = StraightRoad();
  RoadMclParams p;
  p.num_particles = 2000;
  p.seed = 9;
  p.window_length_m = 200.0;
  p.max_window_points = 400;
  p.chamfer_sigma_m = 0.5;  // an exact synthetic road: the window cost of the truth is ~0
  p.place_sigma_m = 0.0;    // road evidence only
  RoadMcl with(p, road.field);
  const FilterOutput a = DriveEast(&with, 250, 0.0, 4e-4, 0);
  p.heading_bias_std_rad_per_m = 0.0;
  RoadMcl without(p, road.field);
  const FilterOutput b = DriveEast(&without, 250, 0.0, 4e-4, 0);
  const double h_with = std::abs(WrapAngle(a.heading_rad)), h_without = std::abs(WrapAngle(b.heading_rad));
  INFO("heading error with bias " << h_with << " rad, without " << h_without << " rad; y " << a.y << " / " << b.y);
  REQUIRE(h_with < 0.02);
  REQUIRE(h_without > 0.02);
  REQUIRE(std::abs(a.y) < 1.5);
}

TEST_CASE("place anchor parameters are validated", "[mcl]") {
  OwnedRoadField road = StraightRoad();
  RoadMclParams p;
  p.place_sigma_m = -1.0;
  REQUIRE_THROWS_WITH(RoadMcl(p, road.field), Catch::Contains("place_sigma_m"));
  p = RoadMclParams();
  p.heading_bias_std_rad_per_m = -1e-4;
  REQUIRE_THROWS_WITH(RoadMcl(p, road.field), Catch::Contains("heading_bias"));
  RoadMclParams q;
  runtime::ReadParams(runtime::ConfigNode::FromString("place_sigma_m: 0\nheading_bias_std_rad_per_m: 0\nseed: 4\n", "test"), &q);
  REQUIRE(q.place_sigma_m == 0.0);
  REQUIRE(q.seed == 4u);
  REQUIRE_THROWS_WITH(runtime::ReadParams(runtime::ConfigNode::FromString("seed: -3\n", "test"), &q),
                      Catch::Contains("expected a value >= 0"));
}

namespace {
// Adds +1 to the log-likelihood of particle 0 on every step that carries landmarks.
class FavourFirst : public ParticleLikelihood {
 public:
  bool AddLogLikelihood(const FilterInput& in, const float*, const float*, const float*, size_t n,
                        double* log_w) override {
    if (!in.has_landmarks || n == 0) return false;
    log_w[0] += 1.0;
    return true;
  }
};

// Two particles on a field that is 0 everywhere (every chamfer cost is 0), a 20-point window.
void TwoParticles(RoadMcl* mcl) {
  mcl->SetParticles({{0.f, 0.f, 0.f, 1.f, 0.5f}, {5.f, 0.f, 0.f, 1.f, 0.5f}});
  std::vector<Eigen::Vector2f> q;
  for (int k = 0; k < 20; ++k) q.emplace_back(-static_cast<float>(k), 0.f);
  mcl->SetWindow(q);
}
}  // namespace

TEST_CASE("an extra particle likelihood weighs until a resample draws from it and never twice", "[mcl]") {
  OwnedRoadField flat = OwnedRoadField::FromFunction(-50.0, -50.0, 0.5, 200, 200, [](double, double) { return 0.0f; },
                                                     [](double, double) { return 0.0; });
  FavourFirst term;
  FilterInput in;
  in.has_landmarks = true;
  const float w0 = static_cast<float>(std::exp(1.0) / (1.0 + std::exp(1.0)));  // e / (1 + e)

  RoadMclParams keep;
  keep.num_particles = 10;  // the floor; SetParticles sets the two
  keep.resample_ess_fraction = 1e-6;  // ESS >= 1: never resample
  RoadMcl a(keep, flat.field);
  a.SetParticleLikelihood(&term);
  TwoParticles(&a);
  a.Update(in);
  REQUIRE_FALSE(a.MeasurementUpdate());
  REQUIRE(a.weights()[0] == Approx(w0).epsilon(1e-5));
  // No resample: the evidence stays in the weights of the next update (which replaces them).
  REQUIRE_FALSE(a.MeasurementUpdate());
  REQUIRE(a.weights()[0] == Approx(w0).epsilon(1e-5));

  RoadMclParams always = keep;
  always.resample_ess_fraction = 1.0;  // ESS 1.65 < 2: resample
  RoadMcl b(always, flat.field);
  b.SetParticleLikelihood(&term);
  TwoParticles(&b);
  b.Update(in);
  REQUIRE(b.MeasurementUpdate());
  // After the resample the drawn set carries the evidence: the next update (no new landmarks)
  // must weigh by the window alone, i.e. uniformly on this flat field: ESS = N, no resample
  // (counted twice, the old evidence would give ESS 1.65 < 2 and resample again).
  REQUIRE_FALSE(b.MeasurementUpdate());
  REQUIRE(b.weights()[0] == Approx(0.5f).epsilon(1e-5));
  REQUIRE(b.weights()[1] == Approx(0.5f).epsilon(1e-5));
}

TEST_CASE("off the road a place match weighs and resamples the cloud", "[mcl]") {
  // 4000 particles spread evenly over x in [-20, 20] m on the road, one confident match labelled
  // off-road at x = 12 m (paper A's off-road mode: no chamfer update there). Weighed by
  // exp(-d^2 / (2 sigma^2)) + f and resampled, the cloud is the mixture of a Gaussian about 12 m
  // (mass sqrt(2 pi) sigma) and the floor over the 40 m (mass 40 f), whose mean and std follow
  // below. Off, the cloud keeps its uniform spread, 40 / sqrt(12) = 11.5 m.
  auto along_std = [](bool on, double* mean) {
    OwnedRoadField road = StraightRoad();
    RoadMclParams p;
    p.num_particles = 4000;
    p.seed = 9;
    p.off_road_place_updates = on;
    RoadMcl mcl(p, road.field);
    std::vector<ParticlePose> cloud;
    for (int k = 0; k < 4000; ++k) cloud.push_back({-20.f + 40.f * (k + 0.5f) / 4000.f, 0.f, 0.f, 1.f, 1.f / 4000.f});
    const std::vector<ParticlePose> out = AfterOffRoadPlace(&mcl, cloud);
    double sw = 0, sx = 0, sxx = 0;
    for (const ParticlePose& q : out) { sw += q.weight; sx += q.weight * q.x; sxx += q.weight * q.x * q.x; }
    *mean = sx / sw;
    return std::sqrt(sxx / sw - *mean * *mean);
  };
  const RoadMclParams d;
  const double sp = d.place_sigma_m, f = d.place_outlier_floor, kPi = 3.14159265358979;
  // The mixture: Gaussian N(12, sigma^2) with mass g (its tails within [-20, 20]: 12 + 3 sigma <
  // 20 holds for sigma <= 2.6; for sigma = 3 the cut tail is 0.4 %, below the tolerance), uniform
  // U(-20, 20) with mass u.
  const double g = std::sqrt(2.0 * kPi) * sp, u = 40.0 * f, a = g / (g + u);
  const double m_exp = a * 12.0;
  const double var_exp = a * (sp * sp + 144.0) + (1.0 - a) * (1600.0 / 12.0) - m_exp * m_exp;
  double m_on = 0, m_off = 0;
  const double s_on = along_std(true, &m_on), s_off = along_std(false, &m_off);
  INFO("on: mean " << m_on << " std " << s_on << "; expected mean " << m_exp << " std " << std::sqrt(var_exp)
                   << "; off: mean " << m_off << " std " << s_off);
  CHECK(s_on == Approx(std::sqrt(var_exp)).epsilon(0.1));
  CHECK(m_on == Approx(m_exp).margin(1.0));
  CHECK(s_off == Approx(40.0 / std::sqrt(12.0)).epsilon(0.02));
}

TEST_CASE("a place match weighs across the heading with place_cross_sigma_m", "[mcl]") {
  // A grid of particles heading east, x in [-20, 20] m, y in [-6, 6] m, one confident match (its
  // node heading east) labelled off-road at (12, 0) (the off-road place update: no chamfer). The
  // resampled cloud's moments are the grid's moments under the weights
  // exp(-dx^2 / (2 sa^2) - dy^2 / (2 sc^2)) + f (sa = place_sigma_m along the heading, x;
  // sc = place_cross_sigma_m across, y), to the resampling noise (2025 draws: ~2 % on a std). A
  // small floor f (0.001): with the default 0.05 the floor's share of the 40 x 12 m grid hides
  // the y-spread of the Gaussian part.
  constexpr double kFloor = 0.001;
  std::vector<ParticlePose> grid;
  for (int i = 0; i <= 80; ++i)
    for (int j = 0; j <= 24; ++j) grid.push_back({-20.f + 0.5f * i, -6.f + 0.5f * j, 0.f, 1.f, 0.f});
  for (ParticlePose& q : grid) q.weight = 1.f / static_cast<float>(grid.size());
  auto moments = [&](const std::vector<ParticlePose>& c, const std::vector<double>& w, double* sx, double* sy) {
    double sw = 0, mx = 0, my = 0, vx = 0, vy = 0;
    for (size_t k = 0; k < c.size(); ++k) { sw += w[k]; mx += w[k] * c[k].x; my += w[k] * c[k].y; }
    mx /= sw; my /= sw;
    for (size_t k = 0; k < c.size(); ++k) {
      vx += w[k] * (c[k].x - mx) * (c[k].x - mx);
      vy += w[k] * (c[k].y - my) * (c[k].y - my);
    }
    *sx = std::sqrt(vx / sw);
    *sy = std::sqrt(vy / sw);
  };
  auto after = [&](double cross_sigma, double* sx, double* sy) {
    OwnedRoadField road = StraightRoad();
    RoadMclParams p;
    p.num_particles = static_cast<int>(grid.size());
    p.seed = 11;
    p.place_cross_sigma_m = cross_sigma;
    p.place_outlier_floor = kFloor;
    RoadMcl mcl(p, road.field);
    const std::vector<ParticlePose> out = AfterOffRoadPlace(&mcl, grid);
    std::vector<double> w;
    for (const ParticlePose& q : out) w.push_back(q.weight);
    moments(out, w, sx, sy);
  };
  auto expected = [&](double sc, double* sx, double* sy) {
    const RoadMclParams d;
    std::vector<double> w;
    for (const ParticlePose& q : grid) {
      const double ex = q.x - 12.0, ey = q.y;
      w.push_back(std::exp(-ex * ex / (2 * d.place_sigma_m * d.place_sigma_m) - ey * ey / (2 * sc * sc)) + kFloor);
    }
    moments(grid, w, sx, sy);
  };
  double ax, ay, ex, ey, ix, iy, jx, jy;
  after(1.5, &ax, &ay);
  expected(1.5, &ex, &ey);
  after(3.0, &ix, &iy);
  expected(3.0, &jx, &jy);
  INFO("cross 1.5: std x " << ax << " y " << ay << " (expected " << ex << ", " << ey << "); isotropic 3: " << ix
                            << ", " << iy << " (expected " << jx << ", " << jy << ")");
  CHECK(ay == Approx(ey).epsilon(0.1));
  CHECK(ax == Approx(ex).epsilon(0.1));
  CHECK(iy == Approx(jy).epsilon(0.1));
  CHECK(ey < 0.8 * jy);  // the two models are told apart beyond the tolerance
}

TEST_CASE("place injection pulls back a cloud converged off by a translation", "[mcl]") {
  // The whole cloud starts 8 m ahead of the truth on a straight road (as after a bad first
  // match): every particle is equally wrong, so the anchors cannot re-weigh it back, and with
  // the scale pinned (std 0.5 %, no walk) the scale selection can move it by at most
  // 3 x 0.5 % x 120 m = 1.8 m. Injected copies at the matches (every 10 m, +-1 m) carry the
  // same window shape 8 m back: the next update prefers them, so the error ends within the
  // place noise and the injection spread (3 m), not at ~8 m.
  OwnedRoadField road = StraightRoad();
  RoadMclParams p;
  p.num_particles = 1000;
  p.seed = 9;
  p.stereo_scale_std = 0.005;
  p.stereo_log_scale_noise_per_sqrt_m = 0.0;
  auto drive = [&](double inject) {
    RoadMclParams q = p;
    q.place_inject_fraction = inject;
    RoadMcl mcl(q, road.field);
    std::vector<ParticlePose> cloud(1000, {8.f, 0.f, 0.f, 1.f, 1e-3f});
    std::mt19937_64 rng(3);
    std::normal_distribution<float> n(0.f, 0.5f);
    for (auto& c : cloud) { c.x += n(rng); c.y = 0.2f * n(rng); }
    mcl.SetParticles(cloud);
    const FilterOutput out = DriveEast(&mcl, 120, 0.0, 0.0, 10, false);
    return std::hypot(out.x - 120.0, out.y);
  };
  const double with = drive(0.05), without = drive(0.0);
  INFO("with injection " << with << " m, without " << without << " m");
  CHECK(without > 5.0);
  CHECK(with < 3.0);
}

TEST_CASE("the window restarts when VO returns after a bridged stretch", "[mcl]") {
  // 30 m of measured VO east at 10 m/s (0.1 s steps), then `bridged` steps of bridged motion
  // (STATUS_DEGRADED, as the node's motion prior feeds them over a dropout), then one measured
  // step. A restart leaves the window spanning only that step (1 m).
  auto drive = [](double restart_after_s, int bridged, double* before_m, double* after_m) {
    OwnedRoadField road = StraightRoad();
    RoadMclParams p;
    p.num_particles = 300;
    p.seed = 5;
    p.window_restart_after_bridge_s = restart_after_s;
    RoadMcl mcl(p, road.field);
    FilterInput first;
    first.has_place = true;
    first.place = PlaceAt(0.0, 0.0);
    mcl.Update(first);
    int64_t t = 0;
    auto step = [&](OdometryStatus status) {
      FilterInput in;
      in.has_vo = true;
      in.vo.prev_utime = t;
      t += 100000;
      in.utime = in.vo.utime = t;
      in.vo.dx = 1.0;
      in.vo.status = status;
      mcl.Update(in);
    };
    for (int i = 0; i < 30; ++i) step(OdometryStatus::kOk);
    for (int i = 0; i < bridged; ++i) step(OdometryStatus::kDegraded);
    *before_m = mcl.window_m();
    step(OdometryStatus::kOk);
    *after_m = mcl.window_m();
    return mcl.window_restarts();
  };
  double before = 0, after = 0;
  CHECK(drive(2.0, 25, &before, &after) == 1);  // 2.5 s bridged
  CHECK(before >= 50.0);  // 55 m driven, window_length_m 100
  CHECK(after <= 1.5);
  CHECK(drive(2.0, 15, &before, &after) == 0);  // 1.5 s: kept
  CHECK(after >= before);
  CHECK(drive(0.0, 25, &before, &after) == 0);  // off
  CHECK(after >= before);
}

TEST_CASE("after a place initialisation OK waits for a second match near the estimate", "[mcl]") {
  // One match at the start initialises; 40 m east on a straight road make the cloud compact
  // (its along-track spread is the init sigma, below ok_mode_std_m). Then: the same match again
  // (same node, same place), a match 200 m ahead (beyond mutual_check_eps_m), and a match at
  // another node at the vehicle (within it). Only the last one corroborates.
  auto run = [](bool needs_second, FilterState* after_one, FilterState* after_same, FilterState* after_far,
                FilterState* after_near) {
    OwnedRoadField road = StraightRoad();
    RoadMclParams p;
    p.num_particles = 500;
    p.seed = 4;
    p.ok_needs_second_place = needs_second;
    RoadMcl mcl(p, road.field);
    *after_one = DriveEast(&mcl, 40, 0.0, 0.0, 0).state;
    int64_t t = 40 * 100000;
    auto step = [&](const PlaceMatch* place) {
      FilterInput in;
      t += 100000;
      in.utime = in.vo.utime = t;
      in.vo.prev_utime = t - 100000;
      in.has_vo = true;
      in.vo.dx = 1.0;
      if (place) {
        in.has_place = true;
        in.place = *place;
      }
      return mcl.Update(in).state;
    };
    const PlaceMatch same = PlaceAt(0.0, 0.0);
    *after_same = step(&same);
    PlaceMatch far = PlaceAt(242.0, 0.0);
    far.node_id = 2;
    *after_far = step(&far);
    PlaceMatch near = PlaceAt(43.0, 0.0);
    near.node_id = 3;
    *after_near = step(&near);
    for (int i = 0; i < 3; ++i) *after_near = step(nullptr);
  };
  FilterState one, same, far, near;
  run(true, &one, &same, &far, &near);
  INFO("on: " << FilterStateName(one) << " " << FilterStateName(same) << " " << FilterStateName(far) << " "
              << FilterStateName(near));
  CHECK(one == FilterState::kInitializing);
  CHECK(same == FilterState::kInitializing);
  CHECK(far == FilterState::kInitializing);
  CHECK(near == FilterState::kOk);
  run(false, &one, &same, &far, &near);
  INFO("off: " << FilterStateName(one));
  CHECK(one == FilterState::kOk);  // the cloud alone would say OK after the first match
}

TEST_CASE("injected copies take the matched node's heading with place_inject_node_heading", "[mcl]") {
  // 1000 particles 8 m beside the road y = 0, all heading 0.6 rad (35 degrees off the road, as a
  // cloud after a camera dropout); one confident match at (0, 0) whose node heads east (0 rad),
  // 8 m from the estimate (within mutual_check_eps_m: it injects). place_inject_fraction 0.05:
  // about 50 copies (random slots, a few drawn twice) land near the match. With the option they
  // head 0 +- init_heading_sigma_rad; without, 0.6 like their source.
  auto near_heading = [](bool node_heading, int* near_match, int* near_match_east) {
    OwnedRoadField road = StraightRoad();
    RoadMclParams p;
    p.num_particles = 1000;
    p.seed = 6;
    p.place_inject_node_heading = node_heading;
    RoadMcl mcl(p, road.field);
    mcl.SetParticles(std::vector<ParticlePose>(1000, {0.f, 8.f, 0.6f, 1.f, 1e-3f}));
    FilterInput in;
    in.utime = 100000;
    in.has_place = true;
    in.place = PlaceAt(0.0, 0.0);
    in.place.on_road = true;
    in.place.heading_known = true;
    mcl.Update(in);
    std::vector<ParticlePose> out;
    mcl.GetParticles(1000, &out);
    *near_match = *near_match_east = 0;
    for (const ParticlePose& q : out) {
      if (std::hypot(q.x, q.y - 8.f) < 1e-3f) continue;  // not moved
      ++*near_match;
      if (std::abs(q.heading_rad) < 3 * p.init_heading_sigma_rad) ++*near_match_east;
    }
  };
  int moved = 0, east = 0;
  near_heading(true, &moved, &east);
  INFO("on: " << moved << " moved, " << east << " heading east");
  CHECK(moved >= 40);  // 50 draws, at most a few slots twice
  CHECK(moved <= 50);
  CHECK(east >= moved - 1);  // 3 sigma: 0.3 % outside
  near_heading(false, &moved, &east);
  INFO("off: " << moved << " moved, " << east << " heading east");
  CHECK(moved >= 40);
  CHECK(east == 0);
}
