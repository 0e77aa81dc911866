#pragma once
// Sparse Cholesky H = L L^T on D x D blocks (private to the solver): D = 3 factorises pose
// graphs, whose unknowns all come in SE(2) triples; D = 1 the scalar Laplacians of the linear
// initialisation, on the same block pattern. CHOLMOD's simplicial factorisation handles
// one scalar at a time (index work per flop); here every update is a fixed-size 3x3 product, the
// same arithmetic as the scalar up-looking algorithm (Davis, "Direct Methods for Sparse Linear
// Systems", 2006, §4.7) with 1 / D^2 of the index work. The columns are taken in the given order
// (the solver's block AMD), so the fill is the scalar factor's.
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

namespace maploc::graph {

template <int D>
class BlockCholesky {
 public:
  using Block = Eigen::Matrix<double, D, D>;

  /// Symbolic analysis of the upper triangle of H in CSC (n = D nb, block k = columns D k ..
  /// D k + D - 1, every block column holding whole D-row blocks above its diagonal, the diagonal
  /// block's upper triangle last). Keeps the pattern's pointers; allocates the factor.
  void Analyze(int n, const int* Hp, const int* Hi);
  /// Numeric factorisation of H's values (same pattern as analysed). False when a pivot is not
  /// above 1e-12 of its diagonal entry of H (rank deficiency: gauge freedom, no information),
  /// the rule the solver applies to CHOLMOD's LDL' pivots.
  bool Factorize(const double* Hx);
  /// Solves H x = b in place (after a successful Factorize).
  void Solve(double* b) const;

  int num_blocks() const { return nb_; }
  int64_t nnz_l() const;   // scalar nonzeros of L (lower triangle with the diagonal)
  double flops() const;    // of one numeric factorisation

 private:
  int nb_ = 0;
  const int* Hp_ = nullptr;
  const int* Hi_ = nullptr;
  std::vector<int> parent_;             // block elimination tree
  std::vector<int> Lp_;                 // column pointers of the strictly lower blocks
  std::vector<int> Li_;                 // their block rows (ascending within a column)
  std::vector<Block, Eigen::aligned_allocator<Block>> Lx_;    // their values
  std::vector<Block, Eigen::aligned_allocator<Block>> Linv_;  // per column: (lower-triangular L_kk)^-1
  std::vector<int> fill_;               // work: next free slot per column while factorising
  std::vector<int> stack_, mark_;       // work: the row reach
  std::vector<Block, Eigen::aligned_allocator<Block>> work_;  // work: a block column of H, scattered
};

using BlockCholesky3 = BlockCholesky<3>;
extern template class BlockCholesky<1>;
extern template class BlockCholesky<3>;

}  // namespace maploc::graph
