#pragma once
// Statistics of an error series (position or heading errors over a run): the columns of paper A's
// Table 1 (mean, median, max) and the RMSE, and the time to localize. Percentile() of
// common/result.hpp is the median.
#include <cmath>
#include <vector>

namespace maploc::eval {

struct ErrorStats {
  int n = 0;  // finite values summarised
  double mean = NAN, median = NAN, max = NAN, rmse = NAN;  // NaN when n == 0
};

/// Over the finite values only: NaN marks a step without an estimate.
ErrorStats SummarizeErrors(const std::vector<double>& errors);

/// Start of the first run of steps with error < threshold_m that lasts at least hold_s or reaches
/// the end of the run; NaN when there is none. `err` may hold NaN for steps
/// without an estimate (they break a run).
double TimeToLocalize(const std::vector<double>& t_s, const std::vector<double>& err, double threshold_m = 10.0,
                      double hold_s = 30.0);

}  // namespace maploc::eval
