// Tracker on simulated scans with clutter and misses; every bound is derived from the
// simulator's parameters (see each comment), not from the tracker's own output.
#include <algorithm>
#include <map>

#include <catch2/catch.hpp>

#include "test_util.hpp"

using namespace maploc::landmarks;
using namespace maploc::landmarks::test;

namespace {

/// Runs one seed and returns, at the last scan, the NEES of the lowest-id confirmed track whose
/// hits all came from one landmark (one sample per seed: tracks of one run share the odometry
/// drift, runs are independent). Returns < 0 when no such track exists.
double OneSeedNees(uint32_t seed, bool use_motion_noise, int scans, double scale_bias = 0.0,
                   double extra_sigma_rel = 0.0) {
  SimParams sp;
  sp.seed = seed;
  sp.clutter_density = 0.0;
  sp.odo_sigma_xy_m = 0.02;
  sp.odo_sigma_heading_rad = 0.002;
  sp.odo_scale_bias = scale_bias;
  Simulator sim(sp);
  TrackerParams tp = ParamsFor(sp);
  tp.use_motion_noise = use_motion_noise;
  tp.extra_motion_sigma_rel = extra_sigma_rel;
  Tracker tracker(tp);
  Labels labels;
  for (int s = 0; s < scans; ++s) {
    const SimScan& scan = sim.Next();
    labels.Add(scan, tracker.Step(scan.obs, scan.motion));
  }
  const Track* best = nullptr;
  int origin = -1;
  for (const Track& t : tracker.tracks()) {
    double purity = 0.0;
    const int k = labels.Majority(t.id, &purity);
    if (!t.confirmed || k < 0 || purity < 1.0) continue;
    if (!best || t.id < best->id) best = &t, origin = k;
  }
  return best ? Nees(*best, sim.LandmarkInOdom(origin)) : -1.0;
}

}  // namespace

TEST_CASE("Track errors are chi-square consistent with exact odometry", "[landmarks][sim]") {
  // No odometry noise and no clutter: every pure confirmed track's error e = p - truth is
  // Gaussian with the filter covariance, independent across tracks, so the summed NEES of n
  // tracks is chi-square with 2n dof. Two-sided 99.8 % bounds.
  double sum = 0.0;
  int n = 0;
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    SimParams sp;
    sp.seed = seed;
    sp.clutter_density = 0.0;
    Simulator sim(sp);
    Tracker tracker(ParamsFor(sp));
    Labels labels;
    for (int s = 0; s < 300; ++s) {
      const SimScan& scan = sim.Next();
      labels.Add(scan, tracker.Step(scan.obs, scan.motion));
    }
    for (const Track& t : tracker.tracks()) {
      double purity = 0.0;
      const int k = labels.Majority(t.id, &purity);
      if (!t.confirmed || k < 0 || purity < 1.0) continue;
      sum += Nees(t, sim.LandmarkInOdom(k));
      ++n;
    }
  }
  INFO("tracks " << n << " summed NEES " << sum);
  REQUIRE(n >= 30);
  REQUIRE(sum > ChiSquareQuantile(2 * n, -kZ999));
  REQUIRE(sum < ChiSquareQuantile(2 * n, kZ999));
}

TEST_CASE("Odometry drift propagated into the tracks keeps them consistent", "[landmarks][sim]") {
  // Noisy odometry (2 cm, 0.002 rad per step): the landmarks drift in the odometry frame.
  // One track per seed, seeds independent: the sum over K seeds is chi-square with 2K dof.
  // Negative control: without the drift process noise the same sum leaves the bound.
  const int K = 60;
  double with = 0.0, without = 0.0;
  int n = 0;
  for (uint32_t seed = 100; seed < 100 + K; ++seed) {
    const double a = OneSeedNees(seed, true, 200);
    const double b = OneSeedNees(seed, false, 200);
    if (a < 0 || b < 0) continue;
    with += a;
    without += b;
    ++n;
  }
  INFO("seeds " << n << " NEES with drift noise " << with << " without " << without);
  REQUIRE(n >= K - 2);
  REQUIRE(with > ChiSquareQuantile(2 * n, -kZ999));
  REQUIRE(with < ChiSquareQuantile(2 * n, kZ999));
  REQUIRE(without > ChiSquareQuantile(2 * n, kZ999));
}

TEST_CASE("An unmodelled odometry scale bias needs the extra motion noise", "[landmarks][sim]") {
  // A 2 % scale error b moves a landmark by b metres per metre travelled in the odometry frame,
  // linearly over the n = 2 R / step = 120 scans a landmark stays in view: far beyond the white
  // 2 cm/step the VO covariance claims, so the chi-square(2K) bound is exceeded. White extra
  // noise of s per metre grows as s sqrt(n) per metre against b n, so s = b sqrt(n) = 0.22 covers
  // a track's whole life, and the same sum must fall below the upper bound again (one-sided:
  // the inflation is deliberately conservative).
  const int K = 40;
  double plain = 0.0, inflated = 0.0;
  int n = 0;
  for (uint32_t seed = 300; seed < 300 + K; ++seed) {
    const double a = OneSeedNees(seed, true, 200, 0.02, 0.0);
    const double b = OneSeedNees(seed, true, 200, 0.02, 0.02 * std::sqrt(2.0 * 30.0 / 0.5));
    if (a < 0 || b < 0) continue;
    plain += a;
    inflated += b;
    ++n;
  }
  INFO("seeds " << n << " NEES plain " << plain << " inflated " << inflated);
  REQUIRE(n >= K - 2);
  REQUIRE(plain > ChiSquareQuantile(2 * n, kZ999));
  REQUIRE(inflated < ChiSquareQuantile(2 * n, kZ999));
}

TEST_CASE("Every true landmark is confirmed and clutter tracks are confirmed rarely", "[landmarks][sim]") {
  SimParams sp;
  sp.clutter_density = 0.005;  // ~14 clutter detections per scan over the 2827 m² view
  sp.odo_sigma_xy_m = 0.01;
  sp.odo_sigma_heading_rad = 0.001;
  const TrackerParams tp = ParamsFor(sp);
  const int N = tp.confirm_n, M = tp.confirm_m;
  const double pg = 1.0 - std::exp(-0.5 * tp.gate_chi2);
  // A landmark misses its first birth only if none of N in-view scans detects it; each
  // tentative life then confirms unless fewer than M-1 of its next N-1 in-view scans associate
  // (q1). Within K = 3N in-view scans failure needs two failed lives or a late birth:
  // P(fail) <= 2 (1-PD)^N + q1².
  const int K = 3 * N;
  const double q1 = BinomialBelow(N - 1, sp.detection_prob * pg, M - 1);
  const double p_fail = 2.0 * std::pow(1.0 - sp.detection_prob, N) + q1 * q1;

  // A clutter-born tentative confirms only if M-1 of its next N-1 scans put a same-class
  // detection inside its gate. The gate is the ellipse d² < gamma of S <= 2 R_max + drift, of
  // area pi gamma sqrt(det S); clutter density per class is lambda / (num_classes - 1) (the
  // simulator draws classes 1..4 uniformly, and landmark detections inside a clutter gate are
  // at most the landmark's own). Union bound over the choices of scans:
  //   P(confirm) <= C(N-1, M-1) p^(M-1),  p = lambda_class pi gamma sqrt(det S_max).
  const double s_max = sp.sigma_range_m + std::max(sp.sigma_range_per_m, sp.sigma_bearing_rad) * sp.max_range_m;
  const double drift_m = (sp.odo_sigma_xy_m + sp.odo_sigma_heading_rad * sp.max_range_m) * std::sqrt(N);
  const double var_max = 2.0 * s_max * s_max + drift_m * drift_m;
  const double lambda_class = sp.clutter_density / (sp.num_classes - 1);
  const double p_gate = lambda_class * M_PI * tp.gate_chi2 * var_max;  // sqrt(det) of var_max I
  const double p_confirm = Binomial(N - 1, M - 1) * std::pow(p_gate, M - 1);

  int landmarks_checked = 0, landmarks_failed = 0, false_confirmed = 0;
  long clutter_total = 0;
  for (uint32_t seed = 1; seed <= 2; ++seed) {
    sp.seed = seed;
    Simulator sim(sp);
    Tracker tracker(tp);
    Labels labels;
    std::vector<int> in_view(sim.num_landmarks(), 0), confirmed_at(sim.num_landmarks(), -1);
    std::set<int32_t> false_ids;
    for (int s = 0; s < 600; ++s) {
      const SimScan& scan = sim.Next();
      clutter_total += std::count(scan.origin.begin(), scan.origin.end(), -1);
      labels.Add(scan, tracker.Step(scan.obs, scan.motion));
      for (int k = 0; k < sim.num_landmarks(); ++k) in_view[k] += sim.LandmarkInView(k) ? 1 : 0;
      for (const Track& t : tracker.tracks()) {
        if (!t.confirmed) continue;
        const int k = labels.Majority(t.id);
        if (k >= 0 && confirmed_at[k] < 0) confirmed_at[k] = in_view[k];
        if (k == -1) false_ids.insert(t.id);
      }
    }
    for (int k = 0; k < sim.num_landmarks(); ++k) {
      if (in_view[k] < K && confirmed_at[k] < 0) continue;  // not seen long enough to judge
      ++landmarks_checked;
      if (confirmed_at[k] < 0 || confirmed_at[k] > K) ++landmarks_failed;
    }
    false_confirmed += static_cast<int>(false_ids.size());
  }
  const double expected_false = clutter_total * p_confirm;
  INFO("checked " << landmarks_checked << " failed " << landmarks_failed << " (bound "
                  << landmarks_checked * p_fail << ") false confirmed " << false_confirmed
                  << " (expected <= " << expected_false << ")");
  REQUIRE(landmarks_checked >= 100);
  REQUIRE(landmarks_checked * p_fail < 0.05);  // so that one failure is already a defect
  REQUIRE(landmarks_failed == 0);
  REQUIRE(false_confirmed <= PoissonUpper(expected_false, 1e-3));
}

TEST_CASE("Tracks of removed landmarks are deleted after the configured misses", "[landmarks][sim]") {
  // Stationary vehicle, ten landmarks in view, no clutter. After removal a confirmed track
  // misses every scan, so it is deleted exactly at its max_consecutive_misses-th miss.
  // Kept landmarks survive: PD = 0.95, 5 consecutive misses have probability 3e-7 per scan.
  SimParams sp;
  sp.num_landmarks = 0;
  sp.speed_mps = 0.0;
  sp.yaw_rate_amplitude_rps = 0.0;
  sp.clutter_density = 0.0;
  sp.detection_prob = 0.95;
  Simulator sim(sp);
  for (int k = 0; k < 10; ++k) {
    const double a = 2.0 * M_PI * k / 10.0, r = 5.0 + 2.0 * k;
    sim.AddLandmark({r * std::cos(a), r * std::sin(a)}, 1 + k % 4, 0.3);
  }
  const TrackerParams tp = ParamsFor(sp);
  Tracker tracker(tp);
  Labels labels;
  for (int s = 0; s < 30; ++s) {
    const SimScan& scan = sim.Next();
    labels.Add(scan, tracker.Step(scan.obs, scan.motion));
  }
  std::map<int, int32_t> track_of;  // landmark -> confirmed track id
  for (const Track& t : tracker.tracks()) {
    if (t.confirmed) track_of[labels.Majority(t.id)] = t.id;
  }
  REQUIRE(track_of.size() == 10);
  for (int k = 0; k < 10; k += 2) sim.Remove(k);
  auto alive = [&](int32_t id) {
    for (const Track& t : tracker.tracks()) {
      if (t.id == id) return true;
    }
    return false;
  };
  std::map<int32_t, double> last_existence;
  for (int miss = 1; miss <= tp.max_consecutive_misses; ++miss) {
    const SimScan& scan = sim.Next();
    labels.Add(scan, tracker.Step(scan.obs, scan.motion));
    for (int k = 0; k < 10; ++k) {
      const int32_t id = track_of[k];
      if (k % 2 == 1) {
        REQUIRE(alive(id));
        continue;
      }
      REQUIRE(alive(id) == (miss < tp.max_consecutive_misses));
      for (const Track& t : tracker.tracks()) {
        if (t.id != id) continue;
        if (last_existence.count(id)) REQUIRE(t.existence < last_existence[id]);  // each miss lowers it
        last_existence[id] = t.existence;
      }
    }
  }
  REQUIRE(tracker.counters().deleted_misses == 5);
}
