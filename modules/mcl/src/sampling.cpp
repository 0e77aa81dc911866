#include "maploc/mcl/sampling.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace maploc::mcl {

Eigen::Vector2d GgdMean(double es, double /*ds*/, const Eigen::Vector2d& ex) { return es * ex; }

Eigen::Matrix2d GgdCovariance(double es, double ds, const Eigen::Vector2d& ex,
                              const Eigen::Matrix2d& sigma_x) {
  // Cov(SX) = E[S^2] E[X X^T] - E[S]^2 E[X] E[X]^T = (ES^2 + DS)(Sx + EX EX^T) - ES^2 EX EX^T
  //         = ES^2 Sx + DS (EX EX^T + Sx); its diagonal is eq. 8.
  return es * es * sigma_x + ds * (ex * ex.transpose() + sigma_x);
}

double EffectiveSampleSize(const std::vector<float>& w) {
  double sum_sq = 0.0;
  for (float v : w) sum_sq += static_cast<double>(v) * v;
  return sum_sq > 0.0 ? 1.0 / sum_sq : 0.0;
}

bool NormaliseLogWeights(const std::vector<double>& log_w, std::vector<float>* w) {
  w->resize(log_w.size());
  double max_lw = -std::numeric_limits<double>::infinity();
  for (double v : log_w)
    if (std::isfinite(v) && v > max_lw) max_lw = v;
  if (!std::isfinite(max_lw) || log_w.empty()) {
    std::fill(w->begin(), w->end(), log_w.empty() ? 0.0f : 1.0f / log_w.size());
    return false;
  }
  double sum = 0.0;
  for (size_t i = 0; i < log_w.size(); ++i) {
    const double e = std::isfinite(log_w[i]) ? std::exp(log_w[i] - max_lw) : 0.0;
    (*w)[i] = static_cast<float>(e);
    sum += e;
  }
  const double inv = 1.0 / sum;  // sum >= 1: the maximum contributes exp(0)
  for (float& v : *w) v = static_cast<float>(v * inv);
  return true;
}

void LowVarianceResample(const std::vector<float>& w, double u01, std::vector<int>* indices) {
  const size_t n = w.size();
  indices->resize(n);
  if (n == 0) return;
  double total = 0.0;
  for (float v : w) total += v;
  const double step = total / n;
  double r = std::clamp(u01, 0.0, std::nextafter(1.0, 0.0)) * step;
  double c = w[0];
  size_t i = 0;
  for (size_t m = 0; m < n; ++m) {
    const double u = r + m * step;
    while (u >= c && i + 1 < n) c += w[++i];
    (*indices)[m] = static_cast<int>(i);
  }
}

double LogMeanExp(const double* l, size_t n) {
  double lmax = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(l[i])) lmax = std::max(lmax, l[i]);
  if (!std::isfinite(lmax)) return -std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(l[i])) sum += std::exp(l[i] - lmax);
  return lmax + std::log(sum / static_cast<double>(n));
}

}  // namespace maploc::mcl
