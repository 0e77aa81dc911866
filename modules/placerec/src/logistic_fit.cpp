#include "maploc/placerec/logistic_fit.hpp"

#include <cmath>

#include "maploc/common/error.hpp"

namespace maploc::placerec {

LogisticFit FitLogistic(const std::vector<double>& d, const std::vector<int>& y, const LogisticFitParams& p) {
  if (d.size() != y.size())
    throw Error("logistic fit: " + std::to_string(d.size()) + " distances but " + std::to_string(y.size()) + " labels");
  LogisticFit fit;
  double mean = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    (y[i] ? fit.positives : fit.negatives)++;
    mean += d[i];
  }
  if (fit.positives == 0 || fit.negatives == 0)
    throw Error("logistic fit: needs both same-place and different-place pairs, got " + std::to_string(fit.positives) +
                " and " + std::to_string(fit.negatives));
  const double n = static_cast<double>(d.size());
  mean /= n;
  double var = 0;
  for (double v : d) var += (v - mean) * (v - mean);
  const double sd = std::sqrt(var / n) > 0 ? std::sqrt(var / n) : 1.0;
  const double w_pos = p.balance_classes ? n / (2.0 * fit.positives) : 1.0;
  const double w_neg = p.balance_classes ? n / (2.0 * fit.negatives) : 1.0;
  // Model p = sigma(a + b z), z = (d - mean) / sd. Newton on the weighted, ridge-regularised NLL.
  double a = 0, b = -1;
  for (fit.iterations = 0; fit.iterations < p.max_iterations; ++fit.iterations) {
    double ga = p.l2 * a, gb = p.l2 * b, haa = p.l2, hab = 0, hbb = p.l2;
    for (size_t i = 0; i < d.size(); ++i) {
      const double z = (d[i] - mean) / sd, w = y[i] ? w_pos : w_neg;
      const double s = 1.0 / (1.0 + std::exp(-(a + b * z)));
      const double r = w * (s - (y[i] ? 1.0 : 0.0)), h = w * s * (1 - s);
      ga += r; gb += r * z; haa += h; hab += h * z; hbb += h * z * z;
    }
    const double det = haa * hbb - hab * hab;
    if (!(det > 0)) break;
    const double da = (hbb * ga - hab * gb) / det, db = (haa * gb - hab * ga) / det;
    a -= da;
    b -= db;
    if (std::fabs(da) + std::fabs(db) < p.tolerance) { fit.converged = true; ++fit.iterations; break; }
  }
  double nll = 0, wsum = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    const double z = (d[i] - mean) / sd, w = y[i] ? w_pos : w_neg, t = a + b * z;
    // log(1 + exp(-t)) for y = 1, log(1 + exp(t)) for y = 0, written overflow-free.
    const double m = y[i] ? -t : t;
    nll += w * (m > 0 ? m + std::log1p(std::exp(-m)) : std::log1p(std::exp(m)));
    wsum += w;
  }
  fit.log_loss = nll / wsum;
  // a + b z = alpha d0 - alpha d  =>  alpha = -b / sd, d0 = mean + a sd / (-b)... with b < 0.
  fit.alpha = -b / sd;
  fit.d0 = b != 0 ? mean - a * sd / b : mean;
  return fit;
}

}  // namespace maploc::placerec
