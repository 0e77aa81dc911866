#include "maploc/landmarks/assignment.hpp"

#include <algorithm>
#include <limits>

namespace maploc::landmarks {

void SolveAssignment(const std::vector<double>& cost, int rows, int cols, double miss_cost,
                     std::vector<int>* row_to_col, std::vector<double>* scratch,
                     std::vector<int>* scratch_int) {
  row_to_col->assign(static_cast<size_t>(std::max(rows, 0)), -1);
  if (rows <= 0) return;
  // Augmented matrix: columns [0, cols) are the detections, column cols + r is row r's
  // private "miss" column. Every row therefore has a feasible column and the optimum never
  // uses a forbidden cell. Indices below are 1-based with index 0 the virtual start column of
  // the shortest-path search.
  const int n = rows;
  const int m = cols + rows;
  auto c = [&](int i, int j) -> double {  // i in [1, n], j in [1, m]
    const int r = i - 1, col = j - 1;
    if (col < cols) return std::min(cost[static_cast<size_t>(r) * cols + col], kForbiddenCost);
    return col - cols == r ? miss_cost : kForbiddenCost;
  };
  scratch->resize(static_cast<size_t>(n + 1 + 2 * (m + 1)));
  scratch_int->resize(static_cast<size_t>(3 * (m + 1)));
  double* u = scratch->data();        // row potentials
  double* v = u + (n + 1);            // column potentials
  double* minv = v + (m + 1);         // reduced distance of each column to the search tree
  int* p = scratch_int->data();       // p[j]: row assigned to column j (0 = none)
  int* way = p + (m + 1);             // predecessor column on the shortest path
  int* used = way + (m + 1);          // column in the search tree
  std::fill(u, u + n + 1, 0.0);
  std::fill(v, v + m + 1, 0.0);
  std::fill(p, p + m + 1, 0);
  const double inf = std::numeric_limits<double>::infinity();

  // Adds rows one at a time; each addition grows a Dijkstra tree on reduced costs
  // c(i, j) - u[i] - v[j] >= 0 until it reaches a free column, then flips the path.
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv, minv + m + 1, inf);
    std::fill(used, used + m + 1, 0);
    std::fill(way, way + m + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = c(i0, j) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {  // augment along the path back to the start column
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= cols; ++j) {
    if (p[j] == 0) continue;
    const int r = p[j] - 1;
    if (cost[static_cast<size_t>(r) * cols + (j - 1)] < kForbiddenCost) (*row_to_col)[r] = j - 1;
  }
}

void SolveGreedy(const std::vector<double>& cost, int rows, int cols, double miss_cost,
                 std::vector<int>* row_to_col, std::vector<int>* scratch_int) {
  row_to_col->assign(static_cast<size_t>(std::max(rows, 0)), -1);
  if (rows <= 0 || cols <= 0) return;
  std::vector<int>& cells = *scratch_int;
  cells.clear();
  for (int k = 0; k < rows * cols; ++k) {
    if (cost[k] < miss_cost && cost[k] < kForbiddenCost) cells.push_back(k);
  }
  const size_t num_cells = cells.size();
  std::sort(cells.begin(), cells.end(), [&](int a, int b) {
    return cost[a] < cost[b] || (cost[a] == cost[b] && a < b);  // deterministic ties
  });
  cells.resize(num_cells + static_cast<size_t>(cols), 0);  // column-used flags after the cells
  int* col_used = cells.data() + num_cells;
  for (size_t k = 0; k < num_cells; ++k) {
    const int r = cells[k] / cols, col = cells[k] % cols;
    if ((*row_to_col)[r] >= 0 || col_used[col]) continue;
    (*row_to_col)[r] = col;
    col_used[col] = 1;
  }
}

double AssignmentCost(const std::vector<double>& cost, int rows, int cols, double miss_cost,
                      const std::vector<int>& row_to_col) {
  double total = 0.0;
  for (int r = 0; r < rows; ++r) {
    const int col = row_to_col[r];
    total += col < 0 ? miss_cost : cost[static_cast<size_t>(r) * cols + col];
  }
  return total;
}

}  // namespace maploc::landmarks
