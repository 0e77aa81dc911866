#include "maploc/eval/error_stats.hpp"

#include <algorithm>

#include "maploc/common/result.hpp"

namespace maploc::eval {

ErrorStats SummarizeErrors(const std::vector<double>& errors) {
  ErrorStats s;
  std::vector<double> v;
  for (double e : errors)
    if (std::isfinite(e)) v.push_back(e);
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  double sum = 0, sum2 = 0;
  for (double e : v) {
    sum += e;
    sum2 += e * e;
  }
  s.mean = sum / v.size();
  s.rmse = std::sqrt(sum2 / v.size());
  s.median = Percentile(v, 50);
  s.max = *std::max_element(v.begin(), v.end());
  return s;
}

double TimeToLocalize(const std::vector<double>& t, const std::vector<double>& err, double thr, double hold_s) {
  const size_t n = t.size();
  double run_start = NAN;
  for (size_t i = 0; i < n; ++i) {
    const bool good = std::isfinite(err[i]) && err[i] < thr;
    if (!good) {
      run_start = NAN;
      continue;
    }
    if (std::isnan(run_start)) run_start = t[i];
    if (t[i] - run_start >= hold_s || i + 1 == n) return run_start;
  }
  return NAN;
}

}  // namespace maploc::eval
