// Marginal covariances from the CHOLMOD factor and the human-readable solver reports.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "maploc/graph/edges.hpp"
#include "solver_impl.hpp"

namespace maploc::graph {

bool Solver::ComputeMarginals(const Graph& graph, const std::vector<int>& variable_indices,
                              std::vector<Eigen::MatrixXd>* covariances) {
  Impl& m = *impl_;
  Summary scratch;
  m.EnsurePattern(graph, options_, &scratch);
  covariances->clear();
  const auto& vars = graph.variables();
  for (int v : variable_indices) {
    const int d = Dim(vars.at(v).type);
    covariances->push_back(Eigen::MatrixXd::Zero(d, d));
  }
  if (m.n == 0) return true;
  m.Linearize(graph);
  m.SetDamping(0.0, Damping::kIdentity, options_.min_diagonal);
  if (!m.Factorize()) return false;
  // Columns of H^-1 for the requested variables, in chunks to bound the dense workspace.
  constexpr int kChunk = 24;
  std::vector<std::pair<int, int>> cols;  // (request index, local row)
  for (size_t k = 0; k < variable_indices.size(); ++k) {
    const int v = variable_indices[k];
    if (m.col0[v] < 0) continue;
    for (int r = 0; r < Dim(vars[v].type); ++r) cols.emplace_back(static_cast<int>(k), r);
  }
  if (m.use_block) {
    std::vector<double> x(m.n);
    for (const auto& [k, r] : cols) {
      std::fill(x.begin(), x.end(), 0.0);
      const int c0 = m.col0[variable_indices[k]];
      x[c0 + r] = 1.0;
      m.block.Solve(x.data());
      Eigen::MatrixXd& cov = (*covariances)[k];
      for (int i = 0; i < cov.rows(); ++i) cov(i, r) = x[c0 + i];
    }
    return true;
  }
  cholmod_dense* Bk = cholmod_zeros(m.n, kChunk, CHOLMOD_REAL, &m.c);
  cholmod_dense *Xk = nullptr, *Yk = nullptr, *Ek = nullptr;
  bool ok = Bk != nullptr;
  for (size_t start = 0; ok && start < cols.size(); start += kChunk) {
    const int nc = static_cast<int>(std::min<size_t>(kChunk, cols.size() - start));
    double* b = static_cast<double*>(Bk->x);
    std::fill(b, b + static_cast<size_t>(m.n) * kChunk, 0.0);
    for (int j = 0; j < nc; ++j) {
      const auto [k, r] = cols[start + j];
      b[static_cast<size_t>(j) * m.n + m.col0[variable_indices[k]] + r] = 1.0;
    }
    if (!cholmod_solve2(CHOLMOD_A, m.L, Bk, nullptr, &Xk, nullptr, &Yk, &Ek, &m.c)) {
      ok = false;
      break;
    }
    const double* x = static_cast<const double*>(Xk->x);
    for (int j = 0; j < nc; ++j) {
      const auto [k, r] = cols[start + j];
      const int c0 = m.col0[variable_indices[k]];
      Eigen::MatrixXd& cov = (*covariances)[k];
      for (int i = 0; i < cov.rows(); ++i) cov(i, r) = x[static_cast<size_t>(j) * m.n + c0 + i];
    }
  }
  if (Bk) cholmod_free_dense(&Bk, &m.c);
  if (Xk) cholmod_free_dense(&Xk, &m.c);
  if (Yk) cholmod_free_dense(&Yk, &m.c);
  if (Ek) cholmod_free_dense(&Ek, &m.c);
  return ok;
}

std::string Summary::BriefReport() const {
  std::ostringstream os;
  os << MethodName(method_used) << ": " << TerminationName(termination) << " (" << message << "), "
     << iterations << " iterations (" << successful_iterations << " accepted), chi2 " << chi2_initial
     << " -> " << chi2_final << ", " << total_ms << " ms";
  return os.str();
}

std::string Summary::FullReport() const {
  std::ostringstream os;
  os << "Solver summary\n"
     << "  method           requested " << MethodName(method_requested) << ", used " << MethodName(method_used) << "\n"
     << "  linear solver    requested CHOLMOD " << FactorizationName(factorization_requested) << ", used "
     << factorization_used << " (ordering " << ordering_used << ")\n"
     << "  problem          " << num_poses << " poses, " << num_points << " points, " << num_edges << " edges, "
     << num_fixed << " fixed" << (gauge_fixed_id >= 0 ? ", gauge: pose " + std::to_string(gauge_fixed_id) + " fixed" : "")
     << "\n"
     << "  linear system    " << num_unknowns << " unknowns, nnz(H upper) " << nnz_h << ", nnz(L) " << nnz_l
     << ", " << factor_flops / 1e6 << " Mflop per factorisation"
     << (analyzed ? " (analysed in this call)" : " (analysis reused)") << "\n"
     << "  iterations       " << iterations << " (" << successful_iterations << " accepted, "
     << factorization_failures << " factorisation failures, " << factorizations << " factorisations)\n"
     << "  chi2             " << chi2_initial << " -> " << chi2_final << " (robust cost " << cost_initial << " -> "
     << cost_final << ")\n"
     << "  start            " << (linear_init ? "linear (LAGO) initialisation" : "given values") << "\n"
     << "  time [ms]        init " << init_ms << ", pattern " << pattern_ms << ", analyze " << analyze_ms << ", linearize " << linearize_ms
     << ", factorize " << factorize_ms << ", solve " << solve_ms << ", evaluate " << evaluate_ms << ", total "
     << total_ms << " (CPU " << total_cpu_ms << ")\n"
     << "  termination      " << TerminationName(termination) << ": " << message << "\n";
  return os.str();
}

}  // namespace maploc::graph
