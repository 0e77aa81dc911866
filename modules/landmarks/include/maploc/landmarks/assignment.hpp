#pragma once
// One-to-one assignment of rows (tracks) to columns (detections) on a dense cost matrix.
#include <vector>

namespace maploc::landmarks {

/// Cost marking a forbidden pair (outside the gate or class mismatch). Any value >= this is
/// treated as forbidden.
constexpr double kForbiddenCost = 1e9;

/// Minimum-cost assignment with the option to leave a row unassigned at cost `miss_cost`
/// (every allowed pair must cost less than miss_cost to be worth taking; gated distances do).
/// `cost` is row-major rows x cols. On return (*row_to_col)[r] is the column of row r or -1.
/// Solved exactly by the shortest-augmenting-path Hungarian method with row/column potentials
/// (Kuhn-Munkres, O(rows² (cols + rows))) on the matrix augmented by one private "miss"
/// column per row. `scratch` and `scratch_int` are reused buffers (grown, never shrunk).
void SolveAssignment(const std::vector<double>& cost, int rows, int cols, double miss_cost,
                     std::vector<int>* row_to_col, std::vector<double>* scratch,
                     std::vector<int>* scratch_int);

/// Greedy alternative: repeatedly takes the cheapest remaining allowed pair (< miss_cost).
/// Not optimal; `scratch_int` is reused.
void SolveGreedy(const std::vector<double>& cost, int rows, int cols, double miss_cost,
                 std::vector<int>* row_to_col, std::vector<int>* scratch_int);

/// Total cost of an assignment (unassigned rows cost miss_cost); for tests and diagnostics.
double AssignmentCost(const std::vector<double>& cost, int rows, int cols, double miss_cost,
                      const std::vector<int>& row_to_col);

}  // namespace maploc::landmarks
