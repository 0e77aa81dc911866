#include "block_cholesky.hpp"

#include <algorithm>
#include <cmath>

namespace maploc::graph {
namespace {

/// The last column of block k holds every row of the block column.
template <int D>
inline int LastCol(int k) {
  return D * k + D - 1;
}

/// The lower Cholesky factor of a D x D SPD block; false when a pivot (the scalar LDL' pivot)
/// is not above tol[i].
template <int D>
bool CholBlock(const Eigen::Matrix<double, D, D>& S, const double* tol, Eigen::Matrix<double, D, D>* Lkk) {
  Eigen::Matrix<double, D, D>& L = *Lkk;
  L.setZero();
  for (int j = 0; j < D; ++j) {
    double d = S(j, j);
    for (int m = 0; m < j; ++m) d -= L(j, m) * L(j, m);
    if (!(d > tol[j])) return false;
    L(j, j) = std::sqrt(d);
    for (int i = j + 1; i < D; ++i) {
      double v = S(i, j);
      for (int m = 0; m < j; ++m) v -= L(i, m) * L(j, m);
      L(i, j) = v / L(j, j);
    }
  }
  return true;
}

/// Inverse of a lower-triangular D x D block (nonzero diagonal), by forward substitution.
template <int D>
Eigen::Matrix<double, D, D> InvLower(const Eigen::Matrix<double, D, D>& L) {
  Eigen::Matrix<double, D, D> R = Eigen::Matrix<double, D, D>::Zero();
  for (int c = 0; c < D; ++c) {
    R(c, c) = 1.0 / L(c, c);
    for (int i = c + 1; i < D; ++i) {
      double v = 0.0;
      for (int m = c; m < i; ++m) v -= L(i, m) * R(m, c);
      R(i, c) = v / L(i, i);
    }
  }
  return R;
}

}  // namespace

template <int D>
void BlockCholesky<D>::Analyze(int n, const int* Hp, const int* Hi) {
  nb_ = n / D;
  Hp_ = Hp;
  Hi_ = Hi;
  // Elimination tree of the block pattern (Liu's algorithm with path compression).
  parent_.assign(nb_, -1);
  std::vector<int> ancestor(nb_, -1);
  std::vector<int> count(nb_, 0);  // strictly lower blocks per column of L
  for (int k = 0; k < nb_; ++k) {
    for (int p = Hp[LastCol<D>(k)]; p < Hp[LastCol<D>(k) + 1]; p += D) {
      for (int i = Hi[p] / D; i != -1 && i < k;) {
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
    for (int p = Hp[LastCol<D>(k)]; p < Hp[LastCol<D>(k) + 1]; p += D) {
      for (int i = Hi[p] / D; i < k && mark_[i] != k; i = parent_[i]) {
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

template <int D>
bool BlockCholesky<D>::Factorize(const double* Hx) {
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
    for (int c = 0; c < D; ++c) {
      const int col = D * k + c;
      for (int p = Hp[col]; p < Hp[col + 1]; ++p) {
        const int r = Hi[p], i = r / D;
        if (i == k) {
          S(r - D * k, c) = Hx[p];
          S(c, r - D * k) = Hx[p];
        } else {
          work_[i](r - D * i, c) = Hx[p];
        }
      }
    }
    for (int p = Hp[LastCol<D>(k)]; p < Hp[LastCol<D>(k) + 1]; p += D) {
      int len = 0;
      for (int i = Hi[p] / D; mark_[i] != k; i = parent_[i]) {
        stack_[len++] = i;  // the path up to a marked node, pushed in reverse below
        mark_[i] = k;
      }
      while (len > 0) stack_[--top] = stack_[--len];
    }
    double tol[D];
    for (int c = 0; c < D; ++c) tol[c] = 1e-12 * std::abs(S(c, c));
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
    if (!CholBlock<D>(S, tol, &Lkk)) return false;
    Linv_[k] = InvLower<D>(Lkk);
  }
  return true;
}

template <int D>
void BlockCholesky<D>::Solve(double* b) const {
  using Vec = Eigen::Map<Eigen::Matrix<double, D, 1>>;
  for (int j = 0; j < nb_; ++j) {  // L y = b
    Vec bj(b + D * j);
    bj = (Linv_[j] * bj).eval();
    for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) Vec(b + D * Li_[p]).noalias() -= Lx_[p] * bj;
  }
  for (int j = nb_ - 1; j >= 0; --j) {  // L^T x = y
    Vec bj(b + D * j);
    for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) bj.noalias() -= Lx_[p].transpose() * Vec(b + D * Li_[p]);
    bj = (Linv_[j].transpose() * bj).eval();
  }
}

template <int D>
int64_t BlockCholesky<D>::nnz_l() const {
  return D * D * static_cast<int64_t>(Lp_.empty() ? 0 : Lp_[nb_]) + D * (D + 1) / 2 * static_cast<int64_t>(nb_);
}

template <int D>
double BlockCholesky<D>::flops() const {
  // Per column j with c strictly lower blocks: the update of the c (c + 1) / 2 block pairs and
  // the block solves, 2 D^3 flops per block product.
  double f = 0.0;
  for (int j = 0; j < nb_; ++j) {
    const double c = Lp_[j + 1] - Lp_[j];
    f += 2.0 * D * D * D * (c * (c + 1) / 2.0 + c);
  }
  return f;
}

template class BlockCholesky<1>;
template class BlockCholesky<3>;

}  // namespace maploc::graph
