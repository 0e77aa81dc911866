#include "block_cholesky.hpp"

#include <algorithm>
#include <cmath>

namespace maploc::graph {
namespace {

/// Block row of the first row of column 3k + 2 (the last column of block k holds every row of
/// the block column).
inline int LastCol(int k) { return 3 * k + 2; }

/// The lower Cholesky factor of a 3x3 SPD block; false when a pivot is not above tol[i].
bool Chol3(const Eigen::Matrix3d& S, const double tol[3], Eigen::Matrix3d* Lkk) {
  Eigen::Matrix3d& L = *Lkk;
  L.setZero();
  const double d0 = S(0, 0);
  if (!(d0 > tol[0])) return false;
  L(0, 0) = std::sqrt(d0);
  L(1, 0) = S(1, 0) / L(0, 0);
  L(2, 0) = S(2, 0) / L(0, 0);
  const double d1 = S(1, 1) - L(1, 0) * L(1, 0);
  if (!(d1 > tol[1])) return false;
  L(1, 1) = std::sqrt(d1);
  L(2, 1) = (S(2, 1) - L(2, 0) * L(1, 0)) / L(1, 1);
  const double d2 = S(2, 2) - L(2, 0) * L(2, 0) - L(2, 1) * L(2, 1);
  if (!(d2 > tol[2])) return false;
  L(2, 2) = std::sqrt(d2);
  return true;
}

/// Inverse of a lower-triangular 3x3 block (nonzero diagonal).
Eigen::Matrix3d InvLower3(const Eigen::Matrix3d& L) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  R(0, 0) = 1.0 / L(0, 0);
  R(1, 1) = 1.0 / L(1, 1);
  R(2, 2) = 1.0 / L(2, 2);
  R(1, 0) = -L(1, 0) * R(0, 0) * R(1, 1);
  R(2, 1) = -L(2, 1) * R(1, 1) * R(2, 2);
  R(2, 0) = -(L(2, 0) * R(0, 0) + L(2, 1) * R(1, 0)) * R(2, 2);
  return R;
}

}  // namespace

void BlockCholesky3::Analyze(int n, const int* Hp, const int* Hi) {
  nb_ = n / 3;
  Hp_ = Hp;
  Hi_ = Hi;
  // Elimination tree of the block pattern (Liu's algorithm with path compression).
  parent_.assign(nb_, -1);
  std::vector<int> ancestor(nb_, -1);
  std::vector<int> count(nb_, 0);  // strictly lower blocks per column of L
  for (int k = 0; k < nb_; ++k) {
    for (int p = Hp[LastCol(k)]; p < Hp[LastCol(k) + 1]; p += 3) {
      for (int i = Hi[p] / 3; i != -1 && i < k;) {
        const int next = ancestor[i];
        ancestor[i] = k;
        if (next == -1) parent_[i] = k;
        i = next;
      }
    }
  }
  // Row counts by the row reach (the same walk Factorize does), column counts from them.
  mark_.assign(nb_, -1);
  stack_.resize(nb_);
  for (int k = 0; k < nb_; ++k) {
    mark_[k] = k;
    for (int p = Hp[LastCol(k)]; p < Hp[LastCol(k) + 1]; p += 3) {
      for (int i = Hi[p] / 3; i < k && mark_[i] != k; i = parent_[i]) {
        mark_[i] = k;
        ++count[i];
      }
    }
  }
  Lp_.assign(nb_ + 1, 0);
  for (int k = 0; k < nb_; ++k) Lp_[k + 1] = Lp_[k] + count[k];
  Li_.assign(Lp_[nb_], 0);
  Lx_.resize(Lp_[nb_]);
  Linv_.resize(nb_);
  fill_.resize(nb_);
  work_.assign(nb_, Block::Zero());
}

bool BlockCholesky3::Factorize(const double* Hx) {
  const int* Hp = Hp_;
  const int* Hi = Hi_;
  for (int k = 0; k < nb_; ++k) fill_[k] = Lp_[k];
  std::fill(mark_.begin(), mark_.end(), -1);
  for (int k = 0; k < nb_; ++k) {
    // Scatter block column k of H (rows above and the diagonal block) and find the row reach
    // of L's row k in topological order (stack_[top..] holds it).
    int top = nb_;
    mark_[k] = k;
    Block S = Block::Zero();
    for (int c = 0; c < 3; ++c) {
      const int col = 3 * k + c;
      for (int p = Hp[col]; p < Hp[col + 1]; ++p) {
        const int r = Hi[p], i = r / 3;
        if (i == k) {
          S(r - 3 * k, c) = Hx[p];
          S(c, r - 3 * k) = Hx[p];
        } else {
          work_[i](r - 3 * i, c) = Hx[p];
        }
      }
    }
    for (int p = Hp[LastCol(k)]; p < Hp[LastCol(k) + 1]; p += 3) {
      int len = 0;
      for (int i = Hi[p] / 3; mark_[i] != k; i = parent_[i]) {
        stack_[len++] = i;  // the path up to a marked node, pushed in reverse below
        mark_[i] = k;
      }
      while (len > 0) stack_[--top] = stack_[--len];
    }
    const double tol[3] = {1e-12 * std::abs(S(0, 0)), 1e-12 * std::abs(S(1, 1)), 1e-12 * std::abs(S(2, 2))};
    // Row k of L: L_kj = (L_jj^-1 x_j)^T for the reach in topological order; each solved block
    // updates the rows below it in column j that belong to row k's reach.
    for (; top < nb_; ++top) {
      const int j = stack_[top];
      const Block Y = Linv_[j] * work_[j];  // = L_kj^T
      work_[j].setZero();
      for (int p = Lp_[j]; p < fill_[j]; ++p) work_[Li_[p]].noalias() -= Lx_[p] * Y;
      S.noalias() -= Y.transpose() * Y;
      Li_[fill_[j]] = k;
      Lx_[fill_[j]++] = Y.transpose();
    }
    Block Lkk;
    if (!Chol3(S, tol, &Lkk)) return false;
    Linv_[k] = InvLower3(Lkk);
  }
  return true;
}

void BlockCholesky3::Solve(double* b) const {
  using Vec = Eigen::Map<Eigen::Vector3d>;
  for (int j = 0; j < nb_; ++j) {  // L y = b
    Vec bj(b + 3 * j);
    bj = (Linv_[j] * bj).eval();
    for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) Vec(b + 3 * Li_[p]).noalias() -= Lx_[p] * bj;
  }
  for (int j = nb_ - 1; j >= 0; --j) {  // L^T x = y
    Vec bj(b + 3 * j);
    for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) bj.noalias() -= Lx_[p].transpose() * Vec(b + 3 * Li_[p]);
    bj = (Linv_[j].transpose() * bj).eval();
  }
}

int64_t BlockCholesky3::nnz_l() const { return 9 * static_cast<int64_t>(Lp_.empty() ? 0 : Lp_[nb_]) + 6 * nb_; }

double BlockCholesky3::flops() const {
  // Per column j with c strictly lower blocks: the update of the c (c + 1) / 2 block pairs and
  // the block solves, 2 * 27 flops per 3x3 product.
  double f = 0.0;
  for (int j = 0; j < nb_; ++j) {
    const double c = Lp_[j + 1] - Lp_[j];
    f += 54.0 * (c * (c + 1) / 2.0 + c);
  }
  return f;
}

}  // namespace maploc::graph
