#include <algorithm>
#include <numeric>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/landmarks/assignment.hpp"

using namespace maploc::landmarks;

namespace {

// Exhaustive optimum: every injective partial map rows -> columns (rows may stay unassigned).
double BruteForce(const std::vector<double>& cost, int rows, int cols, double miss, int r,
                  std::vector<char>* used) {
  if (r == rows) return 0.0;
  double best = miss + BruteForce(cost, rows, cols, miss, r + 1, used);
  for (int c = 0; c < cols; ++c) {
    const double v = cost[r * cols + c];
    if ((*used)[c] || v >= kForbiddenCost) continue;
    (*used)[c] = 1;
    best = std::min(best, v + BruteForce(cost, rows, cols, miss, r + 1, used));
    (*used)[c] = 0;
  }
  return best;
}

void CheckOneToOne(const std::vector<int>& row_to_col, int cols, const std::vector<double>& cost) {
  std::vector<int> count(cols, 0);
  for (size_t r = 0; r < row_to_col.size(); ++r) {
    const int c = row_to_col[r];
    if (c < 0) continue;
    REQUIRE(c < cols);
    REQUIRE(cost[r * cols + c] < kForbiddenCost);  // never a forbidden pair
    REQUIRE(++count[c] == 1);
  }
}

}  // namespace

TEST_CASE("Hungarian assignment equals the exhaustive optimum on random gated matrices", "[landmarks][assignment]") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 12.0);
  std::uniform_int_distribution<int> dim(0, 6);
  const double miss = 9.21;
  std::vector<double> scratch;
  std::vector<int> scratch_int, h, g;
  for (int trial = 0; trial < 400; ++trial) {
    const int rows = dim(rng), cols = dim(rng);
    std::vector<double> cost(rows * cols);
    for (double& c : cost) {
      c = u(rng);
      if (c >= miss) c = kForbiddenCost;  // outside the gate
    }
    SolveAssignment(cost, rows, cols, miss, &h, &scratch, &scratch_int);
    SolveGreedy(cost, rows, cols, miss, &g, &scratch_int);
    CheckOneToOne(h, cols, cost);
    CheckOneToOne(g, cols, cost);
    std::vector<char> used(cols, 0);
    const double opt = BruteForce(cost, rows, cols, miss, 0, &used);
    REQUIRE(AssignmentCost(cost, rows, cols, miss, h) == Approx(opt).margin(1e-9));
    REQUIRE(AssignmentCost(cost, rows, cols, miss, g) >= opt - 1e-9);
  }
}

TEST_CASE("Greedy steals the shared detection where the optimal assignment does not", "[landmarks][assignment]") {
  // Track 0 is closest to detection 0 (1.0) but also gates detection 1 (2.0); track 1 only
  // gates detection 0 (1.5). Greedy takes (0,0) first and leaves track 1 missed:
  // 1.0 + miss = 10.21; the optimum is (0,1) + (1,0) = 3.5.
  const double miss = 9.21, F = kForbiddenCost;
  const std::vector<double> cost = {1.0, 2.0,  //
                                    1.5, F};
  std::vector<double> scratch;
  std::vector<int> scratch_int, h, g;
  SolveAssignment(cost, 2, 2, miss, &h, &scratch, &scratch_int);
  SolveGreedy(cost, 2, 2, miss, &g, &scratch_int);
  REQUIRE(h == std::vector<int>{1, 0});
  REQUIRE(g == std::vector<int>{0, -1});
  REQUIRE(AssignmentCost(cost, 2, 2, miss, h) == Approx(3.5));
}

TEST_CASE("Assignment handles empty and all-forbidden matrices", "[landmarks][assignment]") {
  std::vector<double> scratch;
  std::vector<int> scratch_int, h;
  SolveAssignment({}, 0, 3, 9.21, &h, &scratch, &scratch_int);
  REQUIRE(h.empty());
  SolveAssignment({}, 3, 0, 9.21, &h, &scratch, &scratch_int);
  REQUIRE(h == std::vector<int>{-1, -1, -1});
  const std::vector<double> forbidden(6, kForbiddenCost);
  SolveAssignment(forbidden, 2, 3, 9.21, &h, &scratch, &scratch_int);
  REQUIRE(h == std::vector<int>{-1, -1});
}
