#include <catch2/catch.hpp>

#include "maploc/placerec/logistic_fit.hpp"
#include "vpr_eval.hpp"

#include <cmath>
#include <random>
#include "maploc/common/build_paths.hpp"

using namespace maploc::placerec;

TEST_CASE("AUC-PR of a hand-computed example", "[placerec][eval]") {
  // Ranked TP, FP, TP, FP: points (recall, precision) = (0,1) (.5,1) (.5,.5) (1,2/3) (1,.5);
  // trapezoids: 0.5 * 1 + 0.5 * (0.5 + 2/3) / 2 = 0.791666...
  const std::vector<double> s = {0.9, 0.8, 0.7, 0.6};
  const std::vector<int> y = {1, 0, 1, 0};
  CHECK(AucPr(s, y) == Approx(0.5 + 0.5 * (0.5 + 2.0 / 3.0) / 2));
  // Perfect ranking: area 1; all wrong: 0; ties form one operating point.
  CHECK(AucPr({0.9, 0.8, 0.1}, {1, 1, 0}) == Approx(1.0));
  CHECK(AucPr({0.9, 0.8}, {0, 0}) == 0.0);
  // Ties: one point (recall 1, precision 0.5) joined to (0, 1): area 0.75.
  CHECK(AucPr({0.5, 0.5}, {1, 0}) == Approx(0.75));
}

TEST_CASE("VPR-Bench HOG scores on Corridor give the published AUC-PR and recalls", "[placerec][eval]") {
  // Bundled copy of VPR-Bench's precomputed HOG matrix (tests/data/placerec/README.md); the
  // numbers are the README's, derived with sklearn from the same matrix (independent code).
  const std::string dir = std::string(MAPLOC_SOURCE_DIR) + "/tests/data/placerec/";
  int rows = 0, cols = 0;
  const auto s = ReadMatrixCsv(dir + "HOG_scores.csv", &rows, &cols);
  const auto gt = ReadVprGroundTruth(dir + "ground_truth.csv");
  REQUIRE(rows == 111);
  REQUIRE(cols == 111);
  const VprMetrics m = EvaluateScoreMatrix(s, rows, cols, gt);
  CHECK(m.auc_pr == Approx(0.6971).margin(5e-5));
  CHECK(m.recall1 == Approx(0.4775).margin(5e-5));
  CHECK(m.recall5 == Approx(0.7207).margin(5e-5));
  CHECK(m.recall10 == Approx(0.8288).margin(5e-5));
}

TEST_CASE("Logistic fit recovers the parameters of simulated labels", "[placerec][fit]") {
  // Labels drawn from p(same | d) = 1 / (1 + exp(alpha (d - d0))) with d uniform: the maximum
  // likelihood fit without class balancing is consistent, so it must land near the truth
  // (standard error for 20k samples is ~1 % on alpha).
  const double d0 = 30000, alpha = 1.0 / 2500;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ud(15000, 45000), u01(0, 1);
  std::vector<double> d;
  std::vector<int> y;
  for (int i = 0; i < 20000; ++i) {
    d.push_back(ud(rng));
    y.push_back(u01(rng) < 1.0 / (1.0 + std::exp(alpha * (d.back() - d0))) ? 1 : 0);
  }
  LogisticFitParams p;
  p.balance_classes = false;
  const LogisticFit f = FitLogistic(d, y, p);
  CHECK(f.converged);
  CHECK(f.d0 == Approx(d0).margin(300));
  CHECK(f.alpha == Approx(alpha).epsilon(0.06));
  CHECK_THROWS(FitLogistic({1, 2}, {1, 1}));
}
