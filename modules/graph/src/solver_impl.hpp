#pragma once
// Private to the solver (solver.cpp, solver_init.cpp, solver_marginals.cpp; defined in
// solver_impl.cpp): the CHOLMOD linear system of a Graph.
//
// H is stored as the upper triangle in CSC with a pattern computed once per graph structure:
// every edge knows where its blocks live in H->x, so each iteration writes values in place
// (no triplet sort) and only cholmod_factorize runs; the pattern and cholmod_analyze are redone
// only when the graph's structure_version() changed.
#include <cstdint>
#include <limits>
#include <vector>

#include <cholmod.h>

#include "block_cholesky.hpp"
#include "maploc/graph/solver.hpp"

namespace maploc::graph {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

struct Solver::Impl {
  cholmod_common c;
  cholmod_sparse* H = nullptr;
  cholmod_factor* L = nullptr;
  cholmod_dense* B = nullptr;
  cholmod_dense* X = nullptr;
  cholmod_dense* Y = nullptr;
  cholmod_dense* E = nullptr;

  // Pattern cache, valid for (graph, version, gauge).
  const Graph* graph = nullptr;
  uint64_t version = std::numeric_limits<uint64_t>::max();
  int gauge_var = -1;
  bool block_amd = false;
  int n = 0;
  std::vector<int> col0;       // per variable: first column in H, -1 for fixed ones
  std::vector<int> diag_off;   // per free variable: offset of its diagonal block in its columns
  std::vector<int> edge_off;   // per edge: offset of the off-diagonal block, -1 if none
  std::vector<char> edge_swap; // per edge: var1 comes before var0 in column order
  std::vector<int> diag_index; // per column: position of H(c, c) in H->x
  std::vector<int> active_edges;  // edges touching a free variable
  std::vector<int> block_order;   // free variables in elimination order (block AMD or graph order)
  /// Factorisation kAuto on a graph whose free variables are all poses, in block AMD order: H is
  /// factorised on its 3x3 blocks (BlockCholesky3) and CHOLMOD's L is not used.
  bool use_block = false;
  BlockCholesky3 block;

  std::vector<double> g, hdiag;
  std::vector<Vec3> backup, best;

  Impl();
  ~Impl();
  void FreeNumeric();

  /// Robust cost of the active edges (the rest is constant while iterating).
  double ActiveCost(const Graph& gr) const;
  bool IsFree(const Graph& gr, int v) const { return !gr.variables()[v].fixed && v != gauge_var; }

  // --- Pattern and symbolic analysis (redone when the graph's structure changed) ---------
  /// The fixed pose of the gauge (fix_gauge), -1 when nothing needs fixing.
  int ChooseGauge(const Graph& gr, const SolverOptions& opt) const;
  /// BuildPattern unless the cached one is for this graph, structure and gauge.
  void EnsurePattern(const Graph& gr, const SolverOptions& opt, Summary* s);
  /// Builds the CSC pattern of the upper triangle of H and runs the symbolic analysis.
  void BuildPattern(const Graph& gr, const SolverOptions& opt, Summary* s);
  /// AMD on the symmetric block graph of the free variables; reorders *order.
  void BlockAmd(const Graph& gr, std::vector<int>* order) const;
  struct BlockRows {
    std::vector<std::vector<int>> rows;     // per free variable: the variables above it in its columns
    std::vector<std::vector<int>> row_off;  // ... and their offsets in the column
    int64_t nnz = 0;                        // nonzeros of the upper triangle of H
  };
  void OrderColumns(const Graph& gr, const SolverOptions& opt);
  BlockRows ComputeBlockRows(const Graph& gr);
  void LocateEdges(const Graph& gr, const BlockRows& br);
  void AllocatePattern(const Graph& gr, const BlockRows& br);
  void Analyze(const SolverOptions& opt);

  // --- Numeric: each iteration ------------------------------------------------------------
  /// Fills H and g at the current values; returns the robust cost.
  double Linearize(const Graph& gr);
  template <int D, int DA>
  void AddDiag(int v, const Eigen::Matrix<double, D, DA>& Ja, const Eigen::Matrix<double, D, D>& WO,
               const Eigen::Matrix<double, D, 1>& e);
  /// Adds a diagonal block Hb (upper triangle) and gradient gb of free variable v.
  template <int DA>
  void AddDiagBlock(int v, const Eigen::Matrix<double, DA, DA>& Hb, const Eigen::Matrix<double, DA, 1>& gb);
  /// Adds the off-diagonal block Hb = H(a, b), a before b in column order, in b's columns.
  template <int DA, int DB>
  void AddOffBlock(int b, int off, const Eigen::Matrix<double, DA, DB>& Hb);
  template <int D, int DA, int DB>
  void AddBinary(int k, const Edge& ed, const Eigen::Matrix<double, D, 1>& e, const Eigen::Matrix<double, D, DA>& Ja,
                 const Eigen::Matrix<double, D, DB>& Jb, double w);
  /// H's diagonal := hdiag + lambda D (D: identity or max(hdiag, min_diag)).
  void SetDamping(double lambda, Damping damping, double min_diag);
  /// Numeric factorisation of the current H->x; false when not positive definite.
  bool Factorize();
  /// Solves H dx = -g into dx; false on failure.
  bool SolveStep(std::vector<double>* dx);

  // --- The values -------------------------------------------------------------------------
  void Save(const Graph& gr, std::vector<Vec3>* out) const;
  void Restore(Graph& gr, const std::vector<Vec3>& in) const;
  /// x += dx on the free variables (headings wrapped).
  void Apply(Graph& gr, const std::vector<double>& dx) const;
  double StateNorm(const Graph& gr) const;

  /// Linear initialisation (solver_init.cpp): pure pose graphs with the gauge pose fixed.
  bool CanInitializeLinearly(const Graph& gr) const;
  /// Orientations, then positions, from linear least squares (LAGO); false leaves the graph
  /// in an unspecified state (the caller restores it).
  bool InitializeLinearly(Graph& gr);
  /// Its two Laplacian solves when use_block: on H's block pattern, by BlockCholesky<1>.
  bool InitializeOnBlocks(Graph& gr, const std::vector<double>& theta_tree);
};

}  // namespace maploc::graph
