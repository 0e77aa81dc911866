#pragma once
// Measurement sampling and resampling primitives of the road-constrained MCL (paper A, §2.2).
//
// Gaussian-Gaussian distribution (Definition 1): S ~ N(ES, DS), X ~ N(EX, Sigma_X) independent,
// Y = S X. Moments (eqs. 7-8): EY = ES EX, DY_j = DX_j ES^2 + DS EX_j^2 + DS DX_j.
// The uniform-Gaussian baseline of Jiang et al. 2017: S ~ U(a, b) instead.
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace maploc::mcl {

/// Eq. 7: E[Y] = E[S] E[X].
Eigen::Vector2d GgdMean(double es, double ds, const Eigen::Vector2d& ex);
/// Eq. 8 per component: D[Y_j] = D[X_j] E[S]^2 + D[S] E[X_j]^2 + D[S] D[X_j] (diagonal of the
/// full covariance ES^2 Sx + DS (EX EX^T + Sx), which is also returned off-diagonal).
Eigen::Matrix2d GgdCovariance(double es, double ds, const Eigen::Vector2d& ex,
                              const Eigen::Matrix2d& sigma_x);

/// Variance of U(a, b) and the interval with given mean and variance (moment matching).
inline double UniformVariance(double a, double b) { return (b - a) * (b - a) / 12.0; }

/// Effective sample size 1 / sum w_i^2 of normalised weights.
double EffectiveSampleSize(const std::vector<float>& weights_normalised);

/// Normalises weights in place from log-weights (max-subtracted: no underflow); returns false
/// (and sets uniform weights) when every log-weight is -inf or NaN.
bool NormaliseLogWeights(const std::vector<double>& log_w, std::vector<float>* w);

/// log((1/n) sum exp(l_i)) over l[0, n) (max-subtracted), the log of a particle set's mean
/// likelihood; -inf when n = 0 or no term is finite.
double LogMeanExp(const double* l, size_t n);

/// Low-variance (systematic) resampling (Thrun, Probabilistic Robotics, Table 4.4): one random
/// offset r in [0, 1/N), pointers r + m/N. `u01` is the offset in [0, 1) (scaled by 1/N here) so
/// tests can pass a fixed value. Returns the selected source index per output slot.
void LowVarianceResample(const std::vector<float>& weights_normalised, double u01,
                         std::vector<int>* indices);

}  // namespace maploc::mcl
