#pragma once
// Fit of eq. (3)'s (d0, alpha) to labelled distances ("same place" = 1): 1-D logistic regression
// p(same | d) = 1 / (1 + exp(alpha (d - d0))) by Newton's method (IRLS) on the standardised distance.
#include <string>
#include <vector>

#include "maploc/common/params.hpp"

namespace maploc::placerec {

struct LogisticFitParams {
  bool balance_classes = true;  // weight the classes equally (same-place pairs are rare) [-]
  double l2 = 1e-6;             // ridge on the standardised slope and intercept, keeps separable data finite [-]
  int max_iterations = 50;
  double tolerance = 1e-10;     // on the Newton step [-]

  template <typename A>
  void Serialize(A* a) {
    a->Visit("balance_classes", &balance_classes, "-", "weight the classes equally (same-place pairs are rare)");
    a->Visit("l2", &l2, "-", "ridge on the standardised slope and intercept", params::NonNegative());
    a->Visit("max_iterations", &max_iterations, "-", "Newton iterations", params::AtLeast(1));
    a->Visit("tolerance", &tolerance, "-", "convergence on the Newton step", params::Positive());
  }
};

struct LogisticFit {
  double d0 = 0, alpha = 0;  // eq. (3); alpha > 0 when small distances mean "same place"
  int iterations = 0;
  bool converged = false;
  size_t positives = 0, negatives = 0;
  double log_loss = 0;       // mean (weighted) negative log-likelihood at the solution [nats]
};

/// Throws maploc::Error when a class is empty or the sizes differ.
LogisticFit FitLogistic(const std::vector<double>& distances, const std::vector<int>& same_place,
                        const LogisticFitParams& params = LogisticFitParams());

}  // namespace maploc::placerec
