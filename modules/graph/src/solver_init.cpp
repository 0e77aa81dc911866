// Linear initialisation of a pose graph (Carlone, Aragues, Castellanos, Bona, "A fast and
// accurate approximation for planar pose graph optimization", IJRR 2014, LAGO):
//  1. relative rotations regularised against a spanning tree: delta_ij = z_ij + 2 pi k_ij with
//     k_ij = round((theta_j^tree - theta_i^tree - z_ij) / 2 pi), so that the orientation problem
//     min sum w_ij (theta_j - theta_i - delta_ij)^2 is linear (no wrapping);
//  2. positions given those orientations: min sum w_ij |t_j - t_i - R(theta_i) t_z|^2, linear.
// Both are weighted graph Laplacians with the gauge pose removed, solved with CHOLMOD (one
// analysis, two factorisations). The nonlinear solve starts from there.
#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>

#include "maploc/graph/edges.hpp"
#include "solver_impl.hpp"

namespace maploc::graph {

bool Solver::Impl::CanInitializeLinearly(const Graph& gr) const {
  if (gauge_var < 0) return false;  // anchored graphs (fixed variables, priors) keep their values
  for (const Variable& v : gr.variables()) {
    if (v.type != VariableType::kPose || v.fixed) return false;
  }
  for (const Edge& e : gr.edges()) {
    if (e.type != EdgeType::kOdometry) return false;
  }
  return gr.variables().size() > 1;
}

namespace {

/// Orientations along a spanning tree (breadth-first from the root): theta_tree[w] =
/// theta_tree[u] +- z. False when the graph is disconnected.
bool TreeOrientations(const Graph& gr, int root, std::vector<double>* theta_tree) {
  const auto& vars = gr.variables();
  const auto& edges = gr.edges();
  const int nv = static_cast<int>(vars.size());
  std::vector<std::vector<int>> adj(nv);
  for (size_t k = 0; k < edges.size(); ++k) {
    adj[edges[k].var0].push_back(static_cast<int>(k));
    adj[edges[k].var1].push_back(static_cast<int>(k));
  }
  theta_tree->assign(nv, 0.0);
  std::vector<char> seen(nv, 0);
  std::deque<int> queue{root};
  (*theta_tree)[root] = vars[root].value.z();
  seen[root] = 1;
  while (!queue.empty()) {
    const int u = queue.front();
    queue.pop_front();
    for (int k : adj[u]) {
      const Edge& e = edges[k];
      const int w = e.var0 == u ? e.var1 : e.var0;
      if (seen[w]) continue;
      seen[w] = 1;
      (*theta_tree)[w] = e.var0 == u ? (*theta_tree)[u] + e.measurement.z() : (*theta_tree)[u] - e.measurement.z();
      queue.push_back(w);
    }
  }
  for (char s : seen) {
    if (!s) return false;
  }
  return true;
}

/// The weighted graph Laplacian of the pose graph with the root removed, as CHOLMOD triplets:
/// the same pattern (every unknown's diagonal, one entry per edge) for both problems.
class Laplacian {
 public:
  Laplacian(const Graph& gr, int root, cholmod_common* c) : gr_(gr), c_(c) {
    const int nv = static_cast<int>(gr.variables().size());
    const auto& edges = gr.edges();
    idx_.assign(nv, -1);
    for (int v = 0; v < nv; ++v) {
      if (v != root) idx_[v] = n_++;
    }
    T_ = cholmod_allocate_triplet(n_, n_, 3 * edges.size() + n_, 1, CHOLMOD_REAL, c_);
    if (T_ == nullptr) return;
    for (int v = 0; v < nv; ++v) {
      if (idx_[v] >= 0) Add(idx_[v], idx_[v]);
    }
    edge_slot_.assign(edges.size(), -1);
    for (size_t k = 0; k < edges.size(); ++k) {
      const int a = idx_[edges[k].var0], b = idx_[edges[k].var1];
      if (a >= 0 && b >= 0 && a != b) {
        edge_slot_[k] = static_cast<int>(T_->nnz);
        Add(a, b);
      }
    }
  }
  ~Laplacian() {
    if (T_) cholmod_free_triplet(&T_, c_);
  }
  Laplacian(const Laplacian&) = delete;
  Laplacian& operator=(const Laplacian&) = delete;

  bool ok() const { return T_ != nullptr; }
  int n() const { return n_; }
  int idx(int v) const { return idx_[v]; }
  const std::vector<int>& indices() const { return idx_; }
  /// The Laplacian with edge weights w as an upper-triangular sparse matrix (null on failure).
  cholmod_sparse* Matrix(const std::vector<double>& w) {
    double* Tx = static_cast<double*>(T_->x);
    const int nv = static_cast<int>(idx_.size());
    for (int v = 0, s = 0; v < nv; ++v) {
      if (idx_[v] >= 0) Tx[s++] = 0.0;
    }
    const auto& edges = gr_.edges();
    for (size_t k = 0; k < edges.size(); ++k) {
      const int a = idx_[edges[k].var0], b = idx_[edges[k].var1];
      if (a >= 0) Tx[a] += w[k];
      if (b >= 0) Tx[b] += w[k];
      if (edge_slot_[k] >= 0) Tx[edge_slot_[k]] = -w[k];
    }
    T_->stype = 1;
    return cholmod_triplet_to_sparse(T_, T_->nnz, c_);
  }

 private:
  void Add(int r, int cc) {  // upper triangle entry, value filled later
    static_cast<int*>(T_->i)[T_->nnz] = std::min(r, cc);
    static_cast<int*>(T_->j)[T_->nnz] = std::max(r, cc);
    ++T_->nnz;
  }
  const Graph& gr_;
  cholmod_common* c_;
  std::vector<int> idx_;  // per pose: its unknown, -1 for the root
  int n_ = 0;
  cholmod_triplet* T_ = nullptr;
  std::vector<int> edge_slot_;
};

/// Right-hand side of the orientation problem: w (theta_1 - theta_0 - delta)^2 per edge with
/// delta = z + 2 pi k regularised against the tree; a known root moves over.
void OrientationRhs(const Graph& gr, const std::vector<int>& idx, int root, const std::vector<double>& theta_tree,
                    const std::vector<double>& w_rot, double* b) {
  const auto& edges = gr.edges();
  for (size_t k = 0; k < edges.size(); ++k) {
    const Edge& e = edges[k];
    const double z = e.measurement.z();
    const double delta = z + 2 * M_PI * std::round((theta_tree[e.var1] - theta_tree[e.var0] - z) / (2 * M_PI));
    const int a = idx[e.var0], bb = idx[e.var1];
    if (bb >= 0) b[bb] += w_rot[k] * (delta + (a < 0 ? theta_tree[root] : 0.0));
    if (a >= 0) b[a] -= w_rot[k] * (delta - (bb < 0 ? theta_tree[root] : 0.0));
  }
}

/// Right-hand sides (x then y) of the position problem given the orientations.
void PositionRhs(const Graph& gr, const std::vector<int>& idx, int n, int root, const std::vector<double>& theta,
                 const std::vector<double>& w_pos, double* b) {
  const auto& edges = gr.edges();
  const Vec3 root_value = gr.variables()[root].value;
  for (size_t k = 0; k < edges.size(); ++k) {
    const Edge& e = edges[k];
    const double ci = std::cos(theta[e.var0]), si = std::sin(theta[e.var0]);
    const double dx = ci * e.measurement.x() - si * e.measurement.y();
    const double dy = si * e.measurement.x() + ci * e.measurement.y();
    const int a = idx[e.var0], bb = idx[e.var1];
    for (int d = 0; d < 2; ++d) {
      const double delta = d == 0 ? dx : dy;
      const double t_root = root_value(d);
      double* bd = b + static_cast<size_t>(d) * n;
      if (bb >= 0) bd[bb] += w_pos[k] * (delta + (a < 0 ? t_root : 0.0));
      if (a >= 0) bd[a] -= w_pos[k] * (delta - (bb < 0 ? t_root : 0.0));
    }
  }
}

/// Writes the solved poses; false (values partly written) on a non-finite one.
bool WritePoses(Graph& gr, const std::vector<int>& idx, int n, const std::vector<double>& theta, const double* x) {
  auto& mv = gr.mutable_variables();
  const int nv = static_cast<int>(mv.size());
  for (int v = 0; v < nv; ++v) {
    if (idx[v] < 0) continue;
    const double px = x[idx[v]], py = x[static_cast<size_t>(n) + idx[v]], th = WrapAngle(theta[v]);
    if (!std::isfinite(px) || !std::isfinite(py) || !std::isfinite(th)) return false;
    mv[v].value = Vec3(px, py, th);
  }
  return true;
}

/// Edge weights of the two problems: the heading information, the mean position information.
void Weights(const Graph& gr, std::vector<double>* w_rot, std::vector<double>* w_pos) {
  const auto& edges = gr.edges();
  w_rot->resize(edges.size());
  w_pos->resize(edges.size());
  for (size_t k = 0; k < edges.size(); ++k) {
    (*w_rot)[k] = std::max(edges[k].information(2, 2), 1e-12);
    (*w_pos)[k] = std::max(0.5 * (edges[k].information(0, 0) + edges[k].information(1, 1)), 1e-12);
  }
}

}  // namespace

/// The Laplacian has H's block pattern (one scalar per 3x3 block, the root's row and column
/// removed as H's gauge pose is): it is laid out in H's block order and factorised by the same
/// block algorithm with 1x1 blocks, so neither CHOLMOD nor a triplet sort is involved.
bool Solver::Impl::InitializeOnBlocks(Graph& gr, const std::vector<double>& theta_tree) {
  const auto& edges = gr.edges();
  const int nv = static_cast<int>(gr.variables().size());
  const int nb = n / 3;
  const int* Hp = static_cast<const int*>(H->p);
  const int* Hi = static_cast<const int*>(H->i);
  std::vector<int> idx(nv, -1);
  for (int v = 0; v < nv; ++v) {
    if (col0[v] >= 0) idx[v] = col0[v] / 3;
  }
  // Column k: the block rows above (every third row of H's column 3k), then the diagonal.
  std::vector<int> Lp(nb + 1, 0), Li;
  Li.reserve(static_cast<size_t>(Hp[n] / 9) + nb);
  for (int k = 0; k < nb; ++k) {
    for (int p = Hp[3 * k]; p < Hp[3 * k + 1] - 1; p += 3) Li.push_back(Hi[p] / 3);
    Li.push_back(k);
    Lp[k + 1] = static_cast<int>(Li.size());
  }
  std::vector<double> Lx(Li.size());
  BlockCholesky<1> chol;
  chol.Analyze(nb, Lp.data(), Li.data());
  auto fill = [&](const std::vector<double>& w) {
    std::fill(Lx.begin(), Lx.end(), 0.0);
    for (size_t k = 0; k < edges.size(); ++k) {
      const int a = idx[edges[k].var0], b = idx[edges[k].var1];
      if (a >= 0) Lx[Lp[a + 1] - 1] += w[k];
      if (b >= 0) Lx[Lp[b + 1] - 1] += w[k];
      if (a >= 0 && b >= 0 && a != b) Lx[Lp[std::max(a, b)] + edge_off[k] / 3] -= w[k];
    }
    return chol.Factorize(Lx.data());
  };
  std::vector<double> w_rot, w_pos;
  Weights(gr, &w_rot, &w_pos);
  std::vector<double> rhs(2 * static_cast<size_t>(nb), 0.0);
  if (!fill(w_rot)) return false;
  OrientationRhs(gr, idx, gauge_var, theta_tree, w_rot, rhs.data());
  chol.Solve(rhs.data());
  std::vector<double> theta(nv, theta_tree[gauge_var]);
  for (int v = 0; v < nv; ++v) {
    if (idx[v] >= 0) theta[v] = rhs[idx[v]];
  }
  if (!fill(w_pos)) return false;
  std::fill(rhs.begin(), rhs.end(), 0.0);
  PositionRhs(gr, idx, nb, gauge_var, theta, w_pos, rhs.data());
  chol.Solve(rhs.data());
  chol.Solve(rhs.data() + nb);
  return WritePoses(gr, idx, nb, theta, rhs.data());
}

bool Solver::Impl::InitializeLinearly(Graph& gr) {
  const int nv = static_cast<int>(gr.variables().size());
  const int root = gauge_var;
  std::vector<double> theta_tree;
  if (!TreeOrientations(gr, root, &theta_tree)) return false;  // disconnected: leave the values alone
  if (use_block) return InitializeOnBlocks(gr, theta_tree);
  Laplacian lap(gr, root, &c);  // unknowns: every pose but the root
  if (!lap.ok()) return false;
  const int n = lap.n();
  std::vector<double> w_rot, w_pos;
  Weights(gr, &w_rot, &w_pos);
  bool ok = true;
  cholmod_sparse* A = nullptr;
  cholmod_factor* F = nullptr;
  cholmod_dense* rhs = cholmod_zeros(n, 2, CHOLMOD_REAL, &c);
  cholmod_dense* sol = nullptr;
  // The solver's own common: its ordering settings are for H; save and restore them.
  const int nmethods = c.nmethods, ordering = c.method[0].ordering, postorder = c.postorder;
  // The Laplacian has the block graph of H: H's block elimination order fits it as well.
  std::vector<int> perm;
  if (static_cast<int>(block_order.size()) == n) {
    for (int v : block_order) perm.push_back(lap.idx(v));
  }
  c.nmethods = 1;
  c.method[0].ordering = perm.empty() ? CHOLMOD_AMD : CHOLMOD_GIVEN;
  c.postorder = 0;
  std::vector<double> theta(nv, 0.0);
  // 1. Orientations.
  A = lap.Matrix(w_rot);
  ok = A != nullptr && rhs != nullptr;
  if (ok) F = perm.empty() ? cholmod_analyze(A, &c) : cholmod_analyze_p(A, perm.data(), nullptr, 0, &c);
  ok = ok && F != nullptr && cholmod_factorize(A, F, &c) && c.status == CHOLMOD_OK;
  if (ok) {
    double* b = static_cast<double*>(rhs->x);
    std::fill(b, b + 2 * static_cast<size_t>(n), 0.0);
    OrientationRhs(gr, lap.indices(), root, theta_tree, w_rot, b);
    sol = cholmod_solve(CHOLMOD_A, F, rhs, &c);
    ok = sol != nullptr;
  }
  if (ok) {
    const double* x = static_cast<const double*>(sol->x);
    for (int v = 0; v < nv; ++v) theta[v] = lap.idx(v) >= 0 ? x[lap.idx(v)] : theta_tree[root];
    cholmod_free_dense(&sol, &c);
    // 2. Positions, the same pattern with the translation weights.
    cholmod_free_sparse(&A, &c);
    A = lap.Matrix(w_pos);
    ok = A != nullptr && cholmod_factorize(A, F, &c) && c.status == CHOLMOD_OK;
  }
  if (ok) {
    double* b = static_cast<double*>(rhs->x);
    std::fill(b, b + 2 * static_cast<size_t>(n), 0.0);
    PositionRhs(gr, lap.indices(), n, root, theta, w_pos, b);
    sol = cholmod_solve(CHOLMOD_A, F, rhs, &c);
    ok = sol != nullptr;
  }
  if (ok) ok = WritePoses(gr, lap.indices(), n, theta, static_cast<const double*>(sol->x));
  if (sol) cholmod_free_dense(&sol, &c);
  if (rhs) cholmod_free_dense(&rhs, &c);
  if (A) cholmod_free_sparse(&A, &c);
  if (F) cholmod_free_factor(&F, &c);
  c.nmethods = nmethods;
  c.method[0].ordering = ordering;
  c.postorder = postorder;
  return ok;
}

}  // namespace maploc::graph
