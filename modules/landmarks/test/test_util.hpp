#pragma once
// Statistics and bookkeeping shared by the tracker tests.
#include <cmath>
#include <map>
#include <set>

#include <Eigen/LU>
#include <catch2/catch.hpp>

#include "maploc/sim/landmark_simulator.hpp"
#include "maploc/landmarks/tracker.hpp"

namespace maploc::landmarks::test {

/// Standard normal quantiles used for two-sided 99.8 % bounds.
constexpr double kZ999 = 3.090232;

/// Chi-square quantile with k dof by the Wilson-Hilferty cube approximation (accurate to a
/// fraction of a percent for k >= 10, which is all we use it for).
inline double ChiSquareQuantile(int k, double z) {
  const double a = 2.0 / (9.0 * k);
  const double c = 1.0 - a + z * std::sqrt(a);
  return k * c * c * c;
}

/// Smallest n with P(Poisson(mean) > n) < tail.
inline int PoissonUpper(double mean, double tail) {
  double p = std::exp(-mean), cdf = p;
  int n = 0;
  while (1.0 - cdf >= tail && n < 100000) {
    ++n;
    p *= mean / n;
    cdf += p;
  }
  return n;
}

/// P(X < m) for X ~ Binomial(n, p).
inline double BinomialBelow(int n, double p, int m) {
  double sum = 0.0;
  for (int k = 0; k < m && k <= n; ++k) {
    double c = 1.0;
    for (int i = 0; i < k; ++i) c = c * (n - i) / (i + 1);
    sum += c * std::pow(p, k) * std::pow(1.0 - p, n - k);
  }
  return sum;
}

inline double Binomial(int n, int k) {
  double c = 1.0;
  for (int i = 0; i < k; ++i) c = c * (n - i) / (i + 1);
  return c;
}

/// Which simulated origins fed each track (track id -> origin -> count; origin -1 = clutter),
/// and a check that every scan's association is one-to-one.
class Labels {
 public:
  void Add(const SimScan& scan, const StepReport& report) {
    REQUIRE(report.detection_track_id.size() == scan.origin.size());
    std::set<int32_t> seen;
    for (size_t i = 0; i < scan.origin.size(); ++i) {
      const int32_t id = report.detection_track_id[i];
      if (id < 0) continue;
      REQUIRE(seen.insert(id).second);  // one-to-one: no track takes two detections
      counts_[id][scan.origin[i]]++;
    }
  }
  /// Majority origin of a track (-2 when never seen); purity = majority share of its hits.
  int Majority(int32_t id, double* purity = nullptr) const {
    const auto it = counts_.find(id);
    if (it == counts_.end()) return -2;
    int best = -2, best_n = 0, total = 0;
    for (const auto& [origin, n] : it->second) {
      total += n;
      if (n > best_n) best = origin, best_n = n;
    }
    if (purity) *purity = total > 0 ? static_cast<double>(best_n) / total : 0.0;
    return best;
  }

 private:
  std::map<int32_t, std::map<int, int>> counts_;
};

/// Tracker parameters matching a simulator's sensor model.
inline TrackerParams ParamsFor(const SimParams& sim) {
  TrackerParams p;
  p.detection_prob = sim.detection_prob;
  p.clutter_density = std::max(sim.clutter_density, 1e-4);
  p.max_range_m = sim.max_range_m;
  p.min_range_m = sim.min_range_m;
  p.half_fov_rad = sim.half_fov_rad;
  return p;
}

inline double Nees(const Track& t, const Eigen::Vector2d& truth) {
  const Eigen::Vector2d e = t.p_odom - truth;
  return e.dot(t.cov_odom.inverse() * e);
}

}  // namespace maploc::landmarks::test
