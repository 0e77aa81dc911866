#include <cmath>
#include <limits>
#include <memory>

#include <catch2/catch.hpp>

#include "maploc/runtime/params.hpp"
#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/pathmap_filter.hpp"
#include "maploc/mcl/pathmap/pathmap_window_filter.hpp"
#include "maploc/mcl/pathmap/synthetic.hpp"

using namespace maploc::pathmap;
namespace mcl = maploc::mcl;
using maploc::SE2;

namespace {

mcl::FilterInput InputAt(const SyntheticWorld& w, size_t k, int64_t utime) {
  mcl::FilterInput in;
  in.utime = utime;
  in.has_vo = true;
  in.vo.dx = w.odometry[k].delta.x;
  in.vo.dy = w.odometry[k].delta.y;
  in.vo.dheading = w.odometry[k].delta.theta;
  in.vo.cov = w.odometry[k].cov;
  in.has_landmarks = !w.landmarks[k].empty();
  for (const LandmarkObs& z : w.landmarks[k]) {
    mcl::LandmarkObservation o;
    o.x_body = z.x_body_m;
    o.y_body = z.y_body_m;
    o.cov = z.cov_body;
    o.class_id = z.class_id;
    o.width_m = z.width_m;
    in.landmarks.push_back(o);
  }
  return in;
}

mcl::PlaceMatch PlaceAt(const SE2& t) {
  mcl::PlaceMatch p;
  p.node_id = 1;
  p.x = t.x;
  p.y = t.y;
  p.heading_rad = t.theta;
  p.confident = true;
  p.probability = 0.9;
  return p;
}

}  // namespace

namespace {
// Reads `yaml` into *p through the config archive, strictly (unknown keys throw).
template <typename S>
void ReadYaml(const std::string& yaml, S* p) {
  const maploc::runtime::ConfigNode node = maploc::runtime::ConfigNode::FromString(yaml, "test");
  maploc::runtime::ReadParams(node, p);
  node.CheckAllUsed();
}
}  // namespace

TEST_CASE("Filter parameters are read by name and unknown names are an error", "[pathmap][filter]") {
  PathMapFilterParams p;
  ReadYaml("mcl:\n  num_particles: 500\n  use_landmarks: false\n  measurement:\n    path_sigma_m: 2.5\n", &p);
  REQUIRE(p.mcl.num_particles == 500);
  REQUIRE_FALSE(p.mcl.use_landmarks);
  REQUIRE(p.mcl.measurement.path_sigma_m == 2.5);
  REQUIRE_THROWS_AS(ReadYaml("mcl: {num_particle: 5}\n", &p), maploc::Error);
  REQUIRE_THROWS_AS(ReadYaml("mcl: {measurement: {path_sigma_m: abc}}\n", &p), maploc::Error);
  REQUIRE_THROWS_AS(ReadYaml("mcl: {use_landmarks: maybe}\n", &p), maploc::Error);
  try {
    ReadYaml("mcl: {num_particle: 5}\n", &p);
    FAIL("an unknown name must throw");
  } catch (const maploc::Error& e) {
    REQUIRE(std::string(e.what()).find("num_particles") != std::string::npos);  // the closest name
  }
}

TEST_CASE("Filter initializes from a fix and counts bad VO and landmarks", "[pathmap][filter]") {
  const SyntheticWorld w = MakeSyntheticWorld(SyntheticParams{});
  PathMapFilterParams p;
  p.mcl.num_particles = 500;
  auto index = std::make_shared<const PathMapIndex>(w.map, p.index);
  PathMapFilter f(p, index);
  REQUIRE(f.Name() == "pathmap");
  mcl::FilterInput in = InputAt(w, 0, 100000);
  mcl::FilterOutput out = f.Update(in);
  REQUIRE(out.state == mcl::FilterState::kNotInitialized);
  in = InputAt(w, 1, 200000);
  in.has_fix = true;
  in.fix.x = w.truth[1].x;
  in.fix.y = w.truth[1].y;
  in.fix.cov = Eigen::Matrix2d::Identity() * 4.0;
  out = f.Update(in);
  REQUIRE(out.state != mcl::FilterState::kNotInitialized);
  REQUIRE(out.counters.inits == 1);
  REQUIRE(out.counters.fix_used == 1);
  in = InputAt(w, 2, 300000);
  in.vo.dx = std::numeric_limits<double>::quiet_NaN();
  in.landmarks.resize(1);
  in.has_landmarks = true;
  in.landmarks[0].x_body = std::numeric_limits<double>::infinity();
  out = f.Update(in);
  REQUIRE(out.counters.vo_rejected == 1);
  REQUIRE(out.counters.landmarks_rejected == 1);
  in = InputAt(w, 3, 400000);
  in.vo.status = maploc::OdometryStatus::kLost;
  out = f.Update(in);
  REQUIRE(out.counters.vo_lost == 1);
  std::vector<mcl::ParticlePose> parts;
  f.GetParticles(100, &parts);
  REQUIRE(parts.size() == 100);
  double sw = 0;
  for (const auto& q : parts) sw += q.weight;
  REQUIRE(sw <= 1.0 + 1e-5);
  f.Reset();
  REQUIRE(f.Update(InputAt(w, 4, 500000)).state == mcl::FilterState::kNotInitialized);
}

TEST_CASE("Kidnapping: the mutual check re-initializes from place matches", "[pathmap][filter]") {
  SyntheticParams sp;
  sp.length_m = 700;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  PathMapFilterParams p;
  p.mcl.num_particles = 1000;
  auto index = std::make_shared<const PathMapIndex>(w.map, p.index);
  PathMapFilter f(p, index);
  int64_t t = 0;
  // Localize at the start from a place match, drive 100 m.
  for (size_t k = 0; k < 100; ++k) {
    mcl::FilterInput in = InputAt(w, k, t += 100000);
    if (k == 0) {
      in.has_place = true;
      in.place = PlaceAt(w.truth[0]);
    }
    f.Update(in);
  }
  // The vehicle is carried 300 m ahead; inputs continue from there, place matches every 10 steps
  // (the landmarks repeat every 15 m, so they alone cannot tell the filter it is lost).
  mcl::FilterOutput out;
  int reinit_step = -1;
  for (size_t k = 400; k < 600; ++k) {
    mcl::FilterInput in = InputAt(w, k, t += 100000);
    if (k % 10 == 0) {
      in.has_place = true;
      in.place = PlaceAt(w.truth[k]);
    }
    out = f.Update(in);
    if (out.state == mcl::FilterState::kReinit && reinit_step < 0) reinit_step = static_cast<int>(k);
  }
  REQUIRE(out.counters.reinits >= 1);
  // n_c = 3 disagreeing matches 10 steps apart: re-initialized by the third one.
  REQUIRE(reinit_step > 0);
  REQUIRE(reinit_step <= 400 + 3 * 10);
  const double err = std::hypot(out.x - w.truth[600].x, out.y - w.truth[600].y);
  // Re-converged on the landmarks: same 3-sigma bound as the core convergence tests.
  REQUIRE(err < 3 * std::hypot(sp.landmark_sigma_m, sp.feature_map_sigma_m));
}

TEST_CASE("Aliased place matches scattered over the map do not re-initialize", "[pathmap][filter]") {
  SyntheticParams sp;
  sp.length_m = 600;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  PathMapFilterParams p;
  p.mcl.num_particles = 500;
  auto index = std::make_shared<const PathMapIndex>(w.map, p.index);
  PathMapFilter f(p, index);
  int64_t t = 0;
  mcl::FilterOutput out;
  for (size_t k = 0; k < 120; ++k) {
    mcl::FilterInput in = InputAt(w, k, t += 100000);
    if (k == 0) {
      in.has_place = true;
      in.place = PlaceAt(w.truth[0]);
    }
    // Three consecutive disagreeing matches, each > eps (25 m) from the others: aliasing.
    if (k == 60 || k == 70 || k == 80) {
      in.has_place = true;
      in.place = PlaceAt(w.truth[k == 60 ? 300 : (k == 70 ? 400 : 500)]);
    }
    out = f.Update(in);
  }
  REQUIRE(out.counters.reinits == 0);
  REQUIRE(std::hypot(out.x - w.truth[120].x, out.y - w.truth[120].y) < 3 * std::hypot(sp.landmark_sigma_m, sp.feature_map_sigma_m));
}

// ---- engine=window: paper B's landmark likelihood on paper A's trajectory particles ----

namespace {

// The road of the straight synthetic world (the path runs along +x from the origin).
mcl::OwnedRoadField StraightRoadField() {
  return mcl::OwnedRoadField::FromFunction(
      -100.0, -100.0, 0.5, 1400, 400, [](double, double y) { return static_cast<float>(std::abs(y)); },
      [](double, double) { return 0.0; });
}

// Drives the world with the VO over-reporting forward motion by `scale_bias`; one place match
// (at the truth) initialises. Returns the final position error [m] and the last output.
template <class Filter>
double DriveBiased(Filter* f, const SyntheticWorld& w, double scale_bias, bool landmarks, mcl::FilterOutput* last) {
  mcl::FilterInput first;
  first.has_place = true;
  first.place = PlaceAt(w.truth[0]);
  *last = f->Update(first);
  for (size_t k = 0; k < w.odometry.size(); ++k) {
    mcl::FilterInput in = InputAt(w, k, static_cast<int64_t>(k + 1) * 100000);
    in.vo.dx *= 1.0 + scale_bias;
    in.vo.cov.setZero();  // the filters' own error model
    if (!landmarks) {
      in.has_landmarks = false;
      in.landmarks.clear();
    }
    *last = f->Update(in);
  }
  const SE2& t = w.truth.back();
  return std::hypot(last->x - t.x, last->y - t.y);
}

}  // namespace

TEST_CASE("Window engine without landmarks is paper A step for step", "[pathmap][filter][window]") {
  SyntheticParams sp;
  sp.length_m = 300.0;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  const mcl::OwnedRoadField road = StraightRoadField();
  PathMapWindowParams p;
  p.road.num_particles = 500;
  p.road.seed = 3;
  PathMapWindowFilter b(p, std::make_shared<const PathMapIndex>(w.map, p.index), road.field, nullptr);
  mcl::RoadMcl a(p.road, road.field);
  mcl::FilterOutput oa, ob;
  DriveBiased(&a, w, 0.0, false, &oa);
  DriveBiased(&b, w, 0.0, false, &ob);
  // Same seed, same inputs, the landmark term never called: the same random draws, so equal.
  REQUIRE(ob.x == oa.x);
  REQUIRE(ob.y == oa.y);
  REQUIRE(ob.heading_rad == oa.heading_rad);
  REQUIRE(ob.counters.measurement_updates == oa.counters.measurement_updates);
  REQUIRE(b.Name() == "pathmap");
}

TEST_CASE("Window engine: map features remove the along-track drift a straight road leaves", "[pathmap][filter][window]") {
  // 5 % VO scale bias over 300 m, one place match at the start: on a straight road the chamfer
  // window cannot observe the along-track error, so paper A drifts by the part of the bias the
  // stereo scale prior (sigma 2 %) does not absorb: several metres. Features every 15 m, seen
  // within 25 m with 0.2 m noise against a 0.2 m map error: each association pins the
  // along-track position to ~0.3 m, so the error stays well under 1.5 m (5 sigma).
  SyntheticParams sp;
  sp.length_m = 300.0;
  const SyntheticWorld w = MakeSyntheticWorld(sp);
  const mcl::OwnedRoadField road = StraightRoadField();
  PathMapWindowParams p;
  p.road.num_particles = 1000;
  p.road.seed = 4;
  p.road.place_sigma_m = 0.0;
  PathMapWindowFilter b(p, std::make_shared<const PathMapIndex>(w.map, p.index), road.field, nullptr);
  mcl::RoadMcl a(p.road, road.field);
  mcl::FilterOutput oa, ob;
  const double err_a = DriveBiased(&a, w, 0.05, true, &oa);
  const double err_b = DriveBiased(&b, w, 0.05, true, &ob);
  INFO("paper A " << err_a << " m, window engine " << err_b << " m");
  CHECK(err_a > 3.0);
  CHECK(err_b < 1.5);
  int64_t steps = 0;
  for (const auto& kv : ob.counters.extra)
    if (kv.first == "landmark_steps") steps = kv.second;
  CHECK(steps > 100);
  CHECK(ob.counters.landmarks_used > 100);
}

TEST_CASE("Window engine parameters route to paper A or to the landmark model", "[pathmap][filter][window]") {
  PathMapWindowParams p;
  ReadYaml("road: {num_particles: 700, chamfer_sigma_m: 2.5}\nmeasurement: {gate_chi2: 13.8}\nnode_feature_limit: false\n", &p);
  REQUIRE(p.road.num_particles == 700);
  REQUIRE(p.road.chamfer_sigma_m == 2.5);
  REQUIRE(p.measurement.gate_chi2 == 13.8);
  REQUIRE_FALSE(p.node_feature_limit);
  REQUIRE_THROWS_AS(ReadYaml("measurement: {gate_chi2: x}\n", &p), maploc::Error);
  // Paper A's keys are validated together: ugd_low 3 alone is above the default ugd_high 2.
  std::string err;
  PathMapWindowParams q = p;
  ReadYaml("road: {ugd_low: 3}\n", &q);
  REQUIRE_FALSE(q.Validate(&err));
  ReadYaml("road: {ugd_low: 3, ugd_high: 4}\nmeasurement: {knn: 3}\n", &p);
  REQUIRE(p.Validate(&err));
  REQUIRE(p.road.ugd_low == 3.0);
  REQUIRE(p.road.ugd_high == 4.0);
  REQUIRE(p.measurement.knn == 3);
  try {
    ReadYaml("measurement: {gate_chi: 1}\n", &p);
    FAIL("an unknown name must throw");
  } catch (const maploc::Error& e) {
    REQUIRE(std::string(e.what()).find("gate_chi2") != std::string::npos);  // the closest name
  }
}

TEST_CASE("Window engine counts NaN landmarks and VO and keeps going", "[pathmap][filter][window]") {
  const SyntheticWorld w = MakeSyntheticWorld(SyntheticParams{});
  const mcl::OwnedRoadField road = StraightRoadField();
  PathMapWindowParams p;
  p.road.num_particles = 200;
  PathMapWindowFilter f(p, std::make_shared<const PathMapIndex>(w.map, p.index), road.field, nullptr);
  mcl::FilterInput first;
  first.has_place = true;
  first.place = PlaceAt(w.truth[0]);
  REQUIRE(f.Update(first).state != mcl::FilterState::kNotInitialized);
  mcl::FilterInput in = InputAt(w, 0, 100000);
  in.has_landmarks = true;
  in.landmarks.resize(2);
  in.landmarks[0].x_body = std::numeric_limits<double>::quiet_NaN();
  in.landmarks[1].cov(0, 0) = -1.0;  // not positive definite
  mcl::FilterOutput out = f.Update(in);
  REQUIRE(out.counters.landmarks_rejected == 2);
  REQUIRE(out.counters.landmarks_used == 0);
  in = InputAt(w, 1, 200000);
  in.vo.dx = std::numeric_limits<double>::infinity();
  out = f.Update(in);
  REQUIRE(out.counters.vo_rejected == 1);
  REQUIRE(std::isfinite(out.x));
  REQUIRE(std::isfinite(out.y));
}
