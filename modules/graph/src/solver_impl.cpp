// The CHOLMOD linear system of a Graph (solver_impl.hpp): pattern, linearisation, damping,
// factorisation and the step.
#include "solver_impl.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <amd.h>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/graph/edges.hpp"

namespace maploc::graph {

Solver::Impl::Impl() { cholmod_start(&c); }

Solver::Impl::~Impl() {
  FreeNumeric();
  cholmod_finish(&c);
}

void Solver::Impl::FreeNumeric() {
  if (L) cholmod_free_factor(&L, &c);
  if (H) cholmod_free_sparse(&H, &c);
  if (B) cholmod_free_dense(&B, &c);
  if (X) cholmod_free_dense(&X, &c);
  if (Y) cholmod_free_dense(&Y, &c);
  if (E) cholmod_free_dense(&E, &c);
}

double Solver::Impl::ActiveCost(const Graph& gr) const {
  double sum = 0.0;
  for (const int k : active_edges) sum += gr.edges()[k].kernel.Rho(gr.EdgeChi2(k));
  return sum;
}

void Solver::Impl::BlockAmd(const Graph& gr, std::vector<int>* order) const {
  const int nv = static_cast<int>(gr.variables().size());
  const int nb = static_cast<int>(order->size());
  std::vector<int> block(nv, -1);
  for (int k = 0; k < nb; ++k) block[(*order)[k]] = k;
  std::vector<int> count(nb + 1, 0);
  for (const Edge& e : gr.edges()) {
    if (e.var1 < 0 || block[e.var0] < 0 || block[e.var1] < 0) continue;
    ++count[block[e.var0] + 1];
    ++count[block[e.var1] + 1];
  }
  for (int k = 0; k < nb; ++k) count[k + 1] += count[k];
  std::vector<int> Ap(count), Ai(count[nb]), fill(count.begin(), count.end() - 1);
  for (const Edge& e : gr.edges()) {
    if (e.var1 < 0 || block[e.var0] < 0 || block[e.var1] < 0) continue;
    const int a = block[e.var0], b = block[e.var1];
    Ai[fill[a]++] = b;
    Ai[fill[b]++] = a;
  }
  std::vector<int> P(nb);
  const int status = amd_order(nb, Ap.data(), Ai.data(), P.data(), nullptr, nullptr);
  if (status != AMD_OK && status != AMD_OK_BUT_JUMBLED) return;  // keep the graph order
  std::vector<int> reordered(nb);
  for (int k = 0; k < nb; ++k) reordered[k] = (*order)[P[k]];
  *order = std::move(reordered);
}

/// Column order: the free variables (block AMD or graph order), each its Dim columns.
void Solver::Impl::OrderColumns(const Graph& gr, const SolverOptions& opt) {
  const auto& vars = gr.variables();
  const int nv = static_cast<int>(vars.size());
  col0.assign(nv, -1);
  n = 0;
  std::vector<int>& order = block_order;  // free variables in elimination order
  order.clear();
  for (int v = 0; v < nv; ++v) {
    if (IsFree(gr, v)) order.push_back(v);
  }
  block_amd = opt.ordering == Ordering::kBlockAmd;
  if (block_amd && order.size() > 1) BlockAmd(gr, &order);
  for (int v : order) {
    col0[v] = n;
    n += Dim(vars[v].type);
  }
}

/// Block rows above the diagonal for each free variable (its column block), their offsets in
/// the column and the nonzeros of the upper triangle; sets diag_off.
Solver::Impl::BlockRows Solver::Impl::ComputeBlockRows(const Graph& gr) {
  const auto& vars = gr.variables();
  const int nv = static_cast<int>(vars.size());
  BlockRows br;
  br.rows.resize(nv);
  for (const Edge& e : gr.edges()) {
    if (e.var1 < 0 || col0[e.var0] < 0 || col0[e.var1] < 0) continue;
    int a = e.var0, b = e.var1;
    if (col0[a] > col0[b]) std::swap(a, b);
    br.rows[b].push_back(a);
  }
  br.row_off.resize(nv);
  diag_off.assign(nv, 0);
  for (int v = 0; v < nv; ++v) {
    if (col0[v] < 0) continue;
    auto& r = br.rows[v];
    std::sort(r.begin(), r.end(), [&](int x, int y) { return col0[x] < col0[y]; });
    r.erase(std::unique(r.begin(), r.end()), r.end());
    int off = 0;
    br.row_off[v].reserve(r.size());
    for (int a : r) {
      br.row_off[v].push_back(off);
      off += Dim(vars[a].type);
    }
    diag_off[v] = off;
    const int d = Dim(vars[v].type);
    br.nnz += static_cast<int64_t>(off) * d + d * (d + 1) / 2;
  }
  return br;
}

/// The active edges, and where each binary edge's off-diagonal block lives in its column.
void Solver::Impl::LocateEdges(const Graph& gr, const BlockRows& br) {
  const auto& edges = gr.edges();
  // Edges between fixed variables only add a constant: the iterations skip them.
  active_edges.clear();
  for (size_t k = 0; k < edges.size(); ++k) {
    const Edge& e = edges[k];
    if (col0[e.var0] >= 0 || (e.var1 >= 0 && col0[e.var1] >= 0)) active_edges.push_back(static_cast<int>(k));
  }
  edge_off.assign(edges.size(), -1);
  edge_swap.assign(edges.size(), 0);
  for (size_t k = 0; k < edges.size(); ++k) {
    const Edge& e = edges[k];
    if (e.var1 < 0 || col0[e.var0] < 0 || col0[e.var1] < 0) continue;
    int a = e.var0, b = e.var1;
    if (col0[a] > col0[b]) {
      std::swap(a, b);
      edge_swap[k] = 1;
    }
    const auto& r = br.rows[b];
    const auto it = std::lower_bound(r.begin(), r.end(), a,
                                     [&](int x, int y) { return col0[x] < col0[y]; });
    edge_off[k] = br.row_off[b][it - r.begin()];
  }
}

/// Allocates H and writes its CSC pattern (columns in sequence), zero values.
void Solver::Impl::AllocatePattern(const Graph& gr, const BlockRows& br) {
  const auto& vars = gr.variables();
  H = cholmod_allocate_sparse(n, n, br.nnz, /*sorted=*/1, /*packed=*/1, /*stype=*/1, CHOLMOD_REAL, &c);
  if (H == nullptr) throw Error("graph solver: CHOLMOD could not allocate H");
  int* Hp = static_cast<int*>(H->p);
  int* Hi = static_cast<int*>(H->i);
  int pos = 0;
  for (int v : block_order) {  // column order (CSC columns must be laid out in sequence)
    const int d = Dim(vars[v].type);
    for (int cc = 0; cc < d; ++cc) {
      Hp[col0[v] + cc] = pos;
      for (int a : br.rows[v]) {
        for (int r = 0; r < Dim(vars[a].type); ++r) Hi[pos++] = col0[a] + r;
      }
      for (int r = 0; r <= cc; ++r) Hi[pos++] = col0[v] + r;
      diag_index[col0[v] + cc] = pos - 1;
    }
  }
  Hp[n] = pos;
  std::memset(H->x, 0, sizeof(double) * pos);
}

/// CHOLMOD's settings for the requested factorisation and ordering, then cholmod_analyze.
void Solver::Impl::Analyze(const SolverOptions& opt) {
  if (use_block) {
    block.Analyze(n, static_cast<const int*>(H->p), static_cast<const int*>(H->i));
    return;
  }
  c.supernodal = opt.factorization == Factorization::kSimplicial  ? CHOLMOD_SIMPLICIAL
                 : opt.factorization == Factorization::kSupernodal ? CHOLMOD_SUPERNODAL
                                                                   : CHOLMOD_AUTO;
  if (block_amd) {
    c.nmethods = 1;
    c.method[0].ordering = CHOLMOD_NATURAL;
    c.postorder = 0;  // a postorder relabels the ordering and brings the per-iteration transposes back
  } else if (opt.ordering == Ordering::kDefault) {
    c.nmethods = 0;  // CHOLMOD's default: AMD, then METIS if the fill is poor
  } else {
    c.nmethods = 1;
    c.method[0].ordering = opt.ordering == Ordering::kAmd     ? CHOLMOD_AMD
                           : opt.ordering == Ordering::kMetis ? CHOLMOD_METIS
                           : opt.ordering == Ordering::kNesdis ? CHOLMOD_NESDIS
                                                               : CHOLMOD_NATURAL;
    c.postorder = 1;
  }
  L = cholmod_analyze(H, &c);
  if (L == nullptr) throw Error("graph solver: cholmod_analyze failed (status " + std::to_string(c.status) + ")");
  B = cholmod_zeros(n, 1, CHOLMOD_REAL, &c);
}

void Solver::Impl::BuildPattern(const Graph& gr, const SolverOptions& opt, Summary* s) {
  Stopwatch sw;
  FreeNumeric();
  use_block = false;
  OrderColumns(gr, opt);
  const BlockRows br = ComputeBlockRows(gr);
  LocateEdges(gr, br);
  g.assign(n, 0.0);
  hdiag.assign(n, 0.0);
  diag_index.assign(n, 0);
  s->pattern_ms += sw.ElapsedMs();
  sw.Restart();
  if (n == 0) {
    graph = &gr;
    version = gr.structure_version();
    return;
  }
  AllocatePattern(gr, br);
  use_block = block_amd && opt.factorization == Factorization::kAuto;
  for (int v : block_order) use_block = use_block && gr.variables()[v].type == VariableType::kPose;
  s->pattern_ms += sw.ElapsedMs();
  sw.Restart();
  Analyze(opt);
  s->analyze_ms += sw.ElapsedMs();
  s->analyzed = true;
  graph = &gr;
  version = gr.structure_version();
}

template <int D, int DA>
void Solver::Impl::AddDiag(int v, const Eigen::Matrix<double, D, DA>& Ja, const Eigen::Matrix<double, D, D>& WO,
             const Eigen::Matrix<double, D, 1>& e) {
  const Eigen::Matrix<double, DA, D> JtW = Ja.transpose() * WO;
  const Eigen::Matrix<double, DA, DA> Hb = JtW * Ja;
  const Eigen::Matrix<double, DA, 1> gb = JtW * e;
  const int* Hp = static_cast<const int*>(H->p);
  double* Hx = static_cast<double*>(H->x);
  const int c0 = col0[v];
  for (int cc = 0; cc < DA; ++cc) {
    double* col = Hx + Hp[c0 + cc] + diag_off[v];
    for (int r = 0; r <= cc; ++r) col[r] += Hb(r, cc);
    g[c0 + cc] += gb(cc);
  }
}

template <int DA>
void Solver::Impl::AddDiagBlock(int v, const Eigen::Matrix<double, DA, DA>& Hb, const Eigen::Matrix<double, DA, 1>& gb) {
  const int* Hp = static_cast<const int*>(H->p);
  double* Hx = static_cast<double*>(H->x);
  const int c0 = col0[v];
  for (int cc = 0; cc < DA; ++cc) {
    double* col = Hx + Hp[c0 + cc] + diag_off[v];
    for (int r = 0; r <= cc; ++r) col[r] += Hb(r, cc);
    g[c0 + cc] += gb(cc);
  }
}

template <int DA, int DB>
void Solver::Impl::AddOffBlock(int b, int off, const Eigen::Matrix<double, DA, DB>& Hb) {
  const int* Hp = static_cast<const int*>(H->p);
  double* Hx = static_cast<double*>(H->x);
  for (int cc = 0; cc < DB; ++cc) {
    double* col = Hx + Hp[col0[b] + cc] + off;
    for (int r = 0; r < DA; ++r) col[r] += Hb(r, cc);
  }
}

template <int D, int DA, int DB>
void Solver::Impl::AddBinary(int k, const Edge& ed, const Eigen::Matrix<double, D, 1>& e,
               const Eigen::Matrix<double, D, DA>& Ja, const Eigen::Matrix<double, D, DB>& Jb,
               double w) {
  const Eigen::Matrix<double, D, D> WO = w * ed.information.topLeftCorner<D, D>();
  const int a = ed.var0, b = ed.var1;
  // J^T W once per side; the three blocks and both gradients reuse them.
  const Eigen::Matrix<double, DA, D> JtWa = Ja.transpose().lazyProduct(WO);
  const Eigen::Matrix<double, DB, D> JtWb = Jb.transpose().lazyProduct(WO);
  if (col0[a] >= 0) AddDiagBlock<DA>(a, JtWa.lazyProduct(Ja), JtWa * e);
  if (col0[b] >= 0) AddDiagBlock<DB>(b, JtWb.lazyProduct(Jb), JtWb * e);
  if (edge_off[k] >= 0) {
    if (edge_swap[k]) {
      AddOffBlock<DB, DA>(a, edge_off[k], JtWb.lazyProduct(Ja));
    } else {
      AddOffBlock<DA, DB>(b, edge_off[k], JtWa.lazyProduct(Jb));
    }
  }
}

double Solver::Impl::Linearize(const Graph& gr) {
  std::fill(g.begin(), g.end(), 0.0);
  if (n > 0) std::memset(H->x, 0, sizeof(double) * static_cast<int*>(H->p)[n]);
  const auto& vars = gr.variables();
  const auto& edges = gr.edges();
  double cost = 0.0;
  for (const int k : active_edges) {
    const Edge& ed = edges[k];
    const Variable& v0 = vars[ed.var0];
    switch (ed.type) {
      case EdgeType::kOdometry: {
        Mat3 Ja, Jb;
        const Vec3 e = OdometryError(v0.pose(), vars[ed.var1].pose(),
                                     UnwrappedSE2(ed.measurement.x(), ed.measurement.y(), ed.measurement.z()),
                                     ed.cos_z, ed.sin_z, &Ja, &Jb);
        const double s = e.dot(ed.information * e);
        cost += ed.kernel.Rho(s);
        AddBinary<3, 3, 3>(k, ed, e, Ja, Jb, ed.kernel.Weight(s));
        break;
      }
      case EdgeType::kPoseLandmark: {
        Matrix23d Ja;
        Eigen::Matrix2d Jb;
        const Eigen::Vector2d e = PoseLandmarkError(v0.pose(), vars[ed.var1].point(), ed.measurement.head<2>(), &Ja, &Jb);
        const double s = e.dot(ed.information.topLeftCorner<2, 2>() * e);
        cost += ed.kernel.Rho(s);
        AddBinary<2, 3, 2>(k, ed, e, Ja, Jb, ed.kernel.Weight(s));
        break;
      }
      case EdgeType::kPosePrior: {
        Mat3 J;
        const Vec3 e = PosePriorError(
            v0.pose(), UnwrappedSE2(ed.measurement.x(), ed.measurement.y(), ed.measurement.z()), &J);
        const double s = e.dot(ed.information * e);
        cost += ed.kernel.Rho(s);
        if (col0[ed.var0] >= 0) {
          const Mat3 WO = ed.kernel.Weight(s) * ed.information;
          AddDiag<3, 3>(ed.var0, J, WO, e);
        }
        break;
      }
      case EdgeType::kPointPrior: {
        Eigen::Matrix2d J;
        const Eigen::Vector2d e = PointPriorError(v0.point(), ed.measurement.head<2>(), &J);
        const Eigen::Matrix2d Om = ed.information.topLeftCorner<2, 2>();
        const double s = e.dot(Om * e);
        cost += ed.kernel.Rho(s);
        if (col0[ed.var0] >= 0) {
          const Eigen::Matrix2d WO = ed.kernel.Weight(s) * Om;
          AddDiag<2, 2>(ed.var0, J, WO, e);
        }
        break;
      }
    }
  }
  const double* Hx = static_cast<const double*>(H ? H->x : nullptr);
  for (int cc = 0; cc < n; ++cc) hdiag[cc] = Hx[diag_index[cc]];
  return cost;
}

void Solver::Impl::SetDamping(double lambda, Damping damping, double min_diag) {
  double* Hx = static_cast<double*>(H->x);
  for (int cc = 0; cc < n; ++cc) {
    const double d = damping == Damping::kIdentity ? 1.0 : std::max(hdiag[cc], min_diag);
    Hx[diag_index[cc]] = hdiag[cc] + lambda * d;
  }
}

bool Solver::Impl::Factorize() {
  if (use_block) return block.Factorize(static_cast<const double*>(H->x));
  const int ok = cholmod_factorize(H, L, &c);
  if (!ok || c.status != CHOLMOD_OK || L->minor != L->n) return false;
  if (!L->is_super && !L->is_ll) {
    // LDL' does not fail on a singular H (gauge freedom, unobserved landmark): round-off leaves
    // tiny positive pivots and a huge step. Call a pivot below 1e-12 of its column's diagonal
    // (relative rank deficiency) a failure, as an LL' factorisation would.
    const int* Lp = static_cast<const int*>(L->p);
    const int* perm = static_cast<const int*>(L->Perm);
    const double* Lx = static_cast<const double*>(L->x);
    const double* Hx = static_cast<const double*>(H->x);
    for (int j = 0; j < n; ++j) {
      const double h = Hx[diag_index[perm != nullptr ? perm[j] : j]];
      if (!(Lx[Lp[j]] > 1e-12 * std::abs(h))) return false;
    }
  }
  return true;
}

bool Solver::Impl::SolveStep(std::vector<double>* dx) {
  if (use_block) {
    dx->resize(n);
    for (int cc = 0; cc < n; ++cc) (*dx)[cc] = -g[cc];
    block.Solve(dx->data());
    return std::all_of(dx->begin(), dx->end(), [](double v) { return std::isfinite(v); });
  }
  double* b = static_cast<double*>(B->x);
  for (int cc = 0; cc < n; ++cc) b[cc] = -g[cc];
  if (!cholmod_solve2(CHOLMOD_A, L, B, nullptr, &X, nullptr, &Y, &E, &c)) return false;
  const double* x = static_cast<const double*>(X->x);
  dx->assign(x, x + n);
  for (double v : *dx) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

void Solver::Impl::Save(const Graph& gr, std::vector<Vec3>* out) const {
  out->resize(gr.variables().size());
  for (size_t v = 0; v < out->size(); ++v) (*out)[v] = gr.variables()[v].value;
}

void Solver::Impl::Restore(Graph& gr, const std::vector<Vec3>& in) const {
  auto& vars = gr.mutable_variables();
  for (size_t v = 0; v < in.size(); ++v) vars[v].value = in[v];
}

void Solver::Impl::Apply(Graph& gr, const std::vector<double>& dx) const {
  auto& vars = gr.mutable_variables();
  for (size_t v = 0; v < vars.size(); ++v) {
    const int c0 = col0[v];
    if (c0 < 0) continue;
    Vec3& x = vars[v].value;
    x.x() += dx[c0];
    x.y() += dx[c0 + 1];
    if (vars[v].type == VariableType::kPose) x.z() = WrapSmallAngle(x.z() + dx[c0 + 2]);
  }
}

double Solver::Impl::StateNorm(const Graph& gr) const {
  double s = 0.0;
  for (size_t v = 0; v < gr.variables().size(); ++v) {
    if (col0[v] < 0) continue;
    const auto& x = gr.variables()[v].value;
    s += gr.variables()[v].type == VariableType::kPose ? x.squaredNorm() : x.head<2>().squaredNorm();
  }
  return std::sqrt(s);
}

int Solver::Impl::ChooseGauge(const Graph& gr, const SolverOptions& opt) const {
  if (!opt.fix_gauge) return -1;
  for (const auto& v : gr.variables()) {
    if (v.fixed) return -1;
  }
  for (const auto& e : gr.edges()) {
    if (e.var1 < 0) return -1;
  }
  for (size_t v = 0; v < gr.variables().size(); ++v) {
    if (gr.variables()[v].type == VariableType::kPose) return static_cast<int>(v);
  }
  return -1;
}

void Solver::Impl::EnsurePattern(const Graph& gr, const SolverOptions& opt, Summary* s) {
  const int gauge = ChooseGauge(gr, opt);
  if (graph != &gr || version != gr.structure_version() || gauge != gauge_var || H == nullptr) {
    gauge_var = gauge;
    BuildPattern(gr, opt, s);
  }
}

}  // namespace maploc::graph
