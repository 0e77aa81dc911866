// Gauss-Newton / Levenberg-Marquardt on CHOLMOD (algorithms.md §5.2, §5.4b).
//
// H is stored as the upper triangle in CSC with a pattern computed once per graph structure:
// every edge knows where its blocks live in H->x, so each iteration writes values in place
// (no triplet sort) and only cholmod_factorize runs; cholmod_analyze runs again only when
// the graph's structure_version() changed.
#include "maploc/graph/solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include <time.h>

#include <amd.h>
#include <cholmod.h>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/graph/edges.hpp"

namespace maploc::graph {

const char* MethodName(Method m) {
  return m == Method::kGaussNewton ? "gauss-newton" : "levenberg-marquardt";
}
const char* FactorizationName(Factorization f) {
  switch (f) {
    case Factorization::kAuto: return "auto";
    case Factorization::kSimplicial: return "simplicial";
    case Factorization::kSupernodal: return "supernodal";
  }
  return "?";
}
const char* TerminationName(Termination t) {
  switch (t) {
    case Termination::kConverged: return "converged";
    case Termination::kMaxIterations: return "max_iterations";
    case Termination::kTimeBudget: return "time_budget";
    case Termination::kFailed: return "failed";
    case Termination::kNoVariables: return "no_variables";
  }
  return "?";
}

bool SolverOptions::Validate(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(step_tolerance >= 0.0)) return fail("step_tolerance must be >= 0");
  if (!(cost_tolerance >= 0.0)) return fail("cost_tolerance must be >= 0");
  if (!(gradient_tolerance >= 0.0)) return fail("gradient_tolerance must be >= 0");
  if (!(initial_lambda_tau > 0.0)) return fail("initial_lambda_tau must be > 0");
  if (!(min_diagonal > 0.0)) return fail("min_diagonal must be > 0");
  if (max_consecutive_rejections < 1) return fail("max_consecutive_rejections must be >= 1");
  if (!std::isfinite(max_solve_ms)) return fail("max_solve_ms must be finite");
  return true;
}

namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

const char* OrderingName(int ordering) {
  switch (ordering) {
    case CHOLMOD_NATURAL: return "natural";
    case CHOLMOD_GIVEN: return "given";
    case CHOLMOD_AMD: return "AMD";
    case CHOLMOD_METIS: return "METIS";
    case CHOLMOD_NESDIS: return "NESDIS";
    case CHOLMOD_COLAMD: return "COLAMD";
    case CHOLMOD_POSTORDERED: return "postordered";
  }
  return "?";
}

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

}  // namespace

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

  /// Robust cost of the active edges (the rest is constant while iterating).
  double ActiveCost(const Graph& gr) const {
    double sum = 0.0;
    for (const int k : active_edges) sum += gr.edges()[k].kernel.Rho(gr.EdgeChi2(k));
    return sum;
  }
  std::vector<double> g, hdiag;
  std::vector<Vec3> backup, best;

  Impl() { cholmod_start(&c); }
  ~Impl() {
    FreeNumeric();
    cholmod_finish(&c);
  }
  void FreeNumeric() {
    if (L) cholmod_free_factor(&L, &c);
    if (H) cholmod_free_sparse(&H, &c);
    if (B) cholmod_free_dense(&B, &c);
    if (X) cholmod_free_dense(&X, &c);
    if (Y) cholmod_free_dense(&Y, &c);
    if (E) cholmod_free_dense(&E, &c);
  }

  /// AMD on the symmetric block graph of the free variables; reorders *order.
  void BlockAmd(const Graph& gr, std::vector<int>* order) const {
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

  bool IsFree(const Graph& gr, int v) const { return !gr.variables()[v].fixed && v != gauge_var; }

  /// Builds the CSC pattern of the upper triangle of H and runs the symbolic analysis.
  void BuildPattern(const Graph& gr, const SolverOptions& opt, Summary* s) {
    Stopwatch sw;
    FreeNumeric();
    const auto& vars = gr.variables();
    const auto& edges = gr.edges();
    const int nv = static_cast<int>(vars.size());
    col0.assign(nv, -1);
    n = 0;
    std::vector<int> order;  // free variables in elimination order
    for (int v = 0; v < nv; ++v) {
      if (IsFree(gr, v)) order.push_back(v);
    }
    block_amd = opt.ordering == Ordering::kBlockAmd;
    if (block_amd && order.size() > 1) BlockAmd(gr, &order);
    for (int v : order) {
      col0[v] = n;
      n += Dim(vars[v].type);
    }
    // Block rows above the diagonal for each free variable (its column block).
    std::vector<std::vector<int>> rows(nv);
    for (const Edge& e : edges) {
      if (e.var1 < 0 || col0[e.var0] < 0 || col0[e.var1] < 0) continue;
      int a = e.var0, b = e.var1;
      if (col0[a] > col0[b]) std::swap(a, b);
      rows[b].push_back(a);
    }
    std::vector<std::vector<int>> row_off(nv);
    diag_off.assign(nv, 0);
    int64_t nnz = 0;
    for (int v = 0; v < nv; ++v) {
      if (col0[v] < 0) continue;
      auto& r = rows[v];
      std::sort(r.begin(), r.end(), [&](int x, int y) { return col0[x] < col0[y]; });
      r.erase(std::unique(r.begin(), r.end()), r.end());
      int off = 0;
      row_off[v].reserve(r.size());
      for (int a : r) {
        row_off[v].push_back(off);
        off += Dim(vars[a].type);
      }
      diag_off[v] = off;
      const int d = Dim(vars[v].type);
      nnz += static_cast<int64_t>(off) * d + d * (d + 1) / 2;
    }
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
      const auto& r = rows[b];
      const auto it = std::lower_bound(r.begin(), r.end(), a,
                                       [&](int x, int y) { return col0[x] < col0[y]; });
      edge_off[k] = row_off[b][it - r.begin()];
    }
    g.assign(n, 0.0);
    hdiag.assign(n, 0.0);
    diag_index.assign(n, 0);
    s->pattern_ms += sw.ElapsedMs();
    if (n == 0) {
      graph = &gr;
      version = gr.structure_version();
      return;
    }
    H = cholmod_allocate_sparse(n, n, nnz, /*sorted=*/1, /*packed=*/1, /*stype=*/1, CHOLMOD_REAL, &c);
    if (H == nullptr) throw Error("graph solver: CHOLMOD could not allocate H");
    int* Hp = static_cast<int*>(H->p);
    int* Hi = static_cast<int*>(H->i);
    int pos = 0;
    for (int v : order) {  // column order (CSC columns must be laid out in sequence)
      const int d = Dim(vars[v].type);
      for (int cc = 0; cc < d; ++cc) {
        Hp[col0[v] + cc] = pos;
        for (int a : rows[v]) {
          for (int r = 0; r < Dim(vars[a].type); ++r) Hi[pos++] = col0[a] + r;
        }
        for (int r = 0; r <= cc; ++r) Hi[pos++] = col0[v] + r;
        diag_index[col0[v] + cc] = pos - 1;
      }
    }
    Hp[n] = pos;
    std::memset(H->x, 0, sizeof(double) * pos);
    s->pattern_ms += sw.ElapsedMs();
    sw.Restart();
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
    s->analyze_ms += sw.ElapsedMs();
    s->analyzed = true;
    graph = &gr;
    version = gr.structure_version();
  }

  template <int D, int DA>
  void AddDiag(int v, const Eigen::Matrix<double, D, DA>& Ja, const Eigen::Matrix<double, D, D>& WO,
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

  template <int D, int DA, int DB>
  void AddOff(int b, int off, const Eigen::Matrix<double, D, DA>& Ja,
              const Eigen::Matrix<double, D, DB>& Jb, const Eigen::Matrix<double, D, D>& WO) {
    // Block H(a, b) with a before b in column order: rows of a, columns of variable b.
    const Eigen::Matrix<double, DA, DB> Hb = Ja.transpose() * WO * Jb;
    const int* Hp = static_cast<const int*>(H->p);
    double* Hx = static_cast<double*>(H->x);
    for (int cc = 0; cc < DB; ++cc) {
      double* col = Hx + Hp[col0[b] + cc] + off;
      for (int r = 0; r < DA; ++r) col[r] += Hb(r, cc);
    }
  }

  template <int D, int DA, int DB>
  void AddBinary(int k, const Edge& ed, const Eigen::Matrix<double, D, 1>& e,
                 const Eigen::Matrix<double, D, DA>& Ja, const Eigen::Matrix<double, D, DB>& Jb,
                 double w) {
    const Eigen::Matrix<double, D, D> WO = w * ed.information.topLeftCorner<D, D>();
    const int a = ed.var0, b = ed.var1;
    if (col0[a] >= 0) AddDiag<D, DA>(a, Ja, WO, e);
    if (col0[b] >= 0) AddDiag<D, DB>(b, Jb, WO, e);
    if (edge_off[k] >= 0) {
      if (edge_swap[k]) {
        AddOff<D, DB, DA>(a, edge_off[k], Jb, Ja, WO);
      } else {
        AddOff<D, DA, DB>(b, edge_off[k], Ja, Jb, WO);
      }
    }
  }

  /// Fills H and g at the current values; returns the robust cost.
  double Linearize(const Graph& gr) {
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

  void SetDamping(double lambda, Damping damping, double min_diag) {
    double* Hx = static_cast<double*>(H->x);
    for (int cc = 0; cc < n; ++cc) {
      const double d = damping == Damping::kIdentity ? 1.0 : std::max(hdiag[cc], min_diag);
      Hx[diag_index[cc]] = hdiag[cc] + lambda * d;
    }
  }

  /// Numeric factorisation of the current H->x; false when not positive definite.
  bool Factorize() {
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

  /// Solves H dx = -g into dx; false on failure.
  bool SolveStep(std::vector<double>* dx) {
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

  void Save(const Graph& gr, std::vector<Vec3>* out) const {
    out->resize(gr.variables().size());
    for (size_t v = 0; v < out->size(); ++v) (*out)[v] = gr.variables()[v].value;
  }
  void Restore(Graph& gr, const std::vector<Vec3>& in) const {
    auto& vars = gr.mutable_variables();
    for (size_t v = 0; v < in.size(); ++v) vars[v].value = in[v];
  }
  void Apply(Graph& gr, const std::vector<double>& dx) const {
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
  double StateNorm(const Graph& gr) const {
    double s = 0.0;
    for (size_t v = 0; v < gr.variables().size(); ++v) {
      if (col0[v] < 0) continue;
      const auto& x = gr.variables()[v].value;
      s += gr.variables()[v].type == VariableType::kPose ? x.squaredNorm() : x.head<2>().squaredNorm();
    }
    return std::sqrt(s);
  }

  int ChooseGauge(const Graph& gr, const SolverOptions& opt) const {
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

  void EnsurePattern(const Graph& gr, const SolverOptions& opt, Summary* s) {
    const int gauge = ChooseGauge(gr, opt);
    if (graph != &gr || version != gr.structure_version() || gauge != gauge_var || H == nullptr) {
      gauge_var = gauge;
      BuildPattern(gr, opt, s);
    }
  }
};

Solver::Solver(const SolverOptions& options) : impl_(std::make_unique<Impl>()) { set_options(options); }
Solver::~Solver() = default;

void Solver::set_options(const SolverOptions& options) {
  std::string why;
  if (!options.Validate(&why)) throw Error("graph solver options: " + why);
  if (options.factorization != options_.factorization || options.ordering != options_.ordering) impl_->version = std::numeric_limits<uint64_t>::max();
  options_ = options;
  impl_->c.print = 0;  // statuses are checked and reported in the Summary
  impl_->c.quick_return_if_not_posdef = 1;
}

Summary Solver::Solve(Graph& graph) {
  Stopwatch total;
  const double cpu_start_ms = ThreadCpuMs();
  Impl& m = *impl_;
  const SolverOptions& opt = options_;
  Summary s;
  s.method_requested = s.method_used = opt.method;
  s.factorization_requested = opt.factorization;
  s.num_poses = graph.num_poses();
  s.num_points = graph.num_points();
  s.num_edges = static_cast<int>(graph.edges().size());
  for (const auto& v : graph.variables()) s.num_fixed += v.fixed ? 1 : 0;

  m.EnsurePattern(graph, opt, &s);
  s.gauge_fixed_id = m.gauge_var >= 0 ? graph.variables()[m.gauge_var].id : -1;
  s.num_unknowns = m.n;
  s.nnz_h = m.n > 0 ? static_cast<int*>(m.H->p)[m.n] : 0;
  s.nnz_l = static_cast<int64_t>(m.c.lnz);
  s.factor_flops = m.c.fl;
  if (m.L != nullptr) {
    s.ordering_used = m.block_amd ? std::string("block AMD (CHOLMOD ") + OrderingName(m.L->ordering) + ")"
                                  : OrderingName(m.L->ordering);
  }
  Stopwatch sw;
  double cost = m.n > 0 ? m.Linearize(graph) : graph.RobustCost();
  s.linearize_ms += sw.ElapsedMs();
  s.cost_initial = graph.RobustCost();
  s.chi2_initial = graph.Chi2();
  // Tolerances stay relative to the whole cost, of which the skipped edges are a constant part.
  const double constant_cost = std::max(0.0, s.cost_initial - cost);
  double lambda = 0.0;
  auto finish = [&](Termination t, const std::string& msg) {
    s.termination = t;
    s.message = msg;
    if (opt.method == Method::kGaussNewton && s.factorization_failures > 0) {
      s.message += "; H was singular, GN ran with damping " + std::to_string(lambda);
    }
    s.chi2_final = graph.Chi2();
    s.cost_final = graph.RobustCost();
    if (m.L != nullptr) {
      s.factorization_used = m.L->is_super ? "supernodal LL'" : (m.L->is_ll ? "simplicial LL'" : "simplicial LDL'");
    }
    s.peak_memory_bytes = static_cast<double>(m.c.memory_usage);
    s.total_ms = total.ElapsedMs();
    s.total_cpu_ms = ThreadCpuMs() - cpu_start_ms;
    return s;
  };
  if (m.n == 0) return finish(Termination::kNoVariables, "no free variables");

  const bool lm = opt.method == Method::kLevenbergMarquardt;
  double max_diag = 0.0;
  for (double d : m.hdiag) max_diag = std::max(max_diag, d);
  lambda = lm ? (opt.damping == Damping::kIdentity ? opt.initial_lambda_tau * std::max(max_diag, 1e-12)
                                                          : opt.initial_lambda_tau)
                     : 0.0;
  double nu = 2.0;
  int rejections = 0;
  double best_cost = cost;
  if (!lm) m.Save(graph, &m.best);
  std::vector<double> dx;
  double last_iteration_ms = 0.0;
  Termination term = Termination::kMaxIterations;
  std::string msg = "max_iterations reached";

  auto grad_max = [&]() {
    double gm = 0.0;
    for (double v : m.g) gm = std::max(gm, std::abs(v));
    return gm;
  };
  if (grad_max() <= opt.gradient_tolerance) return finish(Termination::kConverged, "gradient tolerance at the start");

  while (s.iterations < opt.max_iterations) {
    if (opt.max_solve_ms > 0.0 && total.ElapsedMs() + last_iteration_ms > opt.max_solve_ms) {
      term = Termination::kTimeBudget;
      msg = "time budget reached before iteration " + std::to_string(s.iterations + 1);
      break;
    }
    Stopwatch it_sw;
    ++s.iterations;
    IterationInfo info;
    info.iteration = s.iterations;
    info.lambda = lambda;

    sw.Restart();
    m.SetDamping(lambda, opt.damping, opt.min_diagonal);
    bool ok = m.Factorize();
    s.factorize_ms += sw.ElapsedMs();
    if (!ok) {
      ++s.factorization_failures;
      // Not positive definite (gauge freedom, unobservable landmark): raise the damping.
      if (lambda == 0.0) {
        lambda = 1e-9 * std::max(max_diag, 1e-12);
      } else {
        lambda *= nu;
        nu *= 2.0;
      }
      info.accepted = false;
      info.cost = cost;
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      if (++rejections > opt.max_consecutive_rejections) {
        term = Termination::kFailed;
        msg = "H not positive definite even with damping " + std::to_string(lambda);
        break;
      }
      continue;
    }
    sw.Restart();
    ok = m.SolveStep(&dx);
    s.solve_ms += sw.ElapsedMs();
    if (!ok) {
      term = Termination::kFailed;
      msg = "cholmod_solve failed or produced a non-finite step";
      break;
    }
    double dx_norm = 0.0, pred = 0.0;
    for (int cc = 0; cc < m.n; ++cc) {
      dx_norm += dx[cc] * dx[cc];
      const double d = opt.damping == Damping::kIdentity ? 1.0 : std::max(m.hdiag[cc], opt.min_diagonal);
      pred += dx[cc] * (lambda * d * dx[cc] - m.g[cc]);
    }
    dx_norm = std::sqrt(dx_norm);
    info.step_norm = dx_norm;
    const double x_norm = m.StateNorm(graph);
    const bool small_step = dx_norm <= opt.step_tolerance * (x_norm + opt.step_tolerance);
    m.Save(graph, &m.backup);
    m.Apply(graph, dx);
    sw.Restart();
    const double new_cost = m.ActiveCost(graph);
    s.evaluate_ms += sw.ElapsedMs();
    if (small_step) {
      // Converged: keep the last (tiny) step only if it did not raise the cost.
      if (!(new_cost <= cost)) m.Restore(graph, m.backup);
      info.cost = std::min(cost, new_cost);
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      ++s.successful_iterations;
      term = Termination::kConverged;
      msg = "step tolerance";
      break;
    }
    const double rho = pred > 0.0 ? (cost - new_cost) / pred : -1.0;
    info.gain_ratio = rho;
    const bool accept = lm ? (rho > 0.0 && std::isfinite(new_cost)) : std::isfinite(new_cost);
    if (!accept) {
      m.Restore(graph, m.backup);
      lambda *= nu;
      nu *= 2.0;
      info.accepted = false;
      info.cost = cost;
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      last_iteration_ms = info.iteration_ms;
      if (++rejections > opt.max_consecutive_rejections) {
        // The cost cannot be decreased along any damped GN direction: a (numerical) minimum.
        term = s.successful_iterations > 0 ? Termination::kConverged : Termination::kFailed;
        msg = "cost cannot be decreased further";
        break;
      }
      continue;
    }
    rejections = 0;
    ++s.successful_iterations;
    if (lm) {
      const double t = 2.0 * rho - 1.0;
      lambda *= std::max(1.0 / 3.0, 1.0 - t * t * t);
      nu = 2.0;
    }
    const double old_cost = cost;
    cost = new_cost;
    if (!lm && cost < best_cost) {
      best_cost = cost;
      m.Save(graph, &m.best);
    }
    info.cost = cost;
    const bool small_change = std::abs(old_cost - cost) <= opt.cost_tolerance * (old_cost + constant_cost);
    if (small_change) {
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      term = Termination::kConverged;
      msg = "cost tolerance";
      break;
    }
    sw.Restart();
    m.Linearize(graph);
    s.linearize_ms += sw.ElapsedMs();
    info.iteration_ms = it_sw.ElapsedMs();
    s.trace.push_back(info);
    last_iteration_ms = info.iteration_ms;
    if (grad_max() <= opt.gradient_tolerance) {
      term = Termination::kConverged;
      msg = "gradient tolerance";
      break;
    }
    // Convergence test with the factor of the previous iteration (a chord step): near the
    // optimum H changes little, so -g^T H_old^-1 g predicts the decrease the next Gauss-Newton
    // step can bring (model F + 2 g^T dx + dx^T H dx, no 1/2). Below the cost tolerance there
    // is no point in another factorisation; the chord step is kept if it lowers the cost.
    if (opt.use_chord_test) {
      sw.Restart();
      const bool solved = m.SolveStep(&dx);
      s.solve_ms += sw.ElapsedMs();
      double predicted = 0.0;
      for (int cc = 0; solved && cc < m.n; ++cc) predicted -= m.g[cc] * dx[cc];
      if (solved && predicted >= 0.0 && predicted < opt.cost_tolerance * (cost + constant_cost)) {
        m.Save(graph, &m.backup);
        m.Apply(graph, dx);
        sw.Restart();
        const double chord_cost = m.ActiveCost(graph);
        s.evaluate_ms += sw.ElapsedMs();
        if (!(chord_cost <= cost)) m.Restore(graph, m.backup);
        else cost = chord_cost;
        if (!lm && cost < best_cost) {
          best_cost = cost;
          m.Save(graph, &m.best);
        }
        term = Termination::kConverged;
        msg = "predicted decrease below the cost tolerance (chord test)";
        break;
      }
    }
  }
  if (!lm && m.ActiveCost(graph) > best_cost) {
    m.Restore(graph, m.best);  // GN is not monotone: hand back the best iterate
    msg += " (best iterate restored)";
  }
  return finish(term, msg);
}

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
     << factorization_failures << " factorisation failures)\n"
     << "  chi2             " << chi2_initial << " -> " << chi2_final << " (robust cost " << cost_initial << " -> "
     << cost_final << ")\n"
     << "  time [ms]        pattern " << pattern_ms << ", analyze " << analyze_ms << ", linearize " << linearize_ms
     << ", factorize " << factorize_ms << ", solve " << solve_ms << ", evaluate " << evaluate_ms << ", total "
     << total_ms << " (CPU " << total_cpu_ms << ")\n"
     << "  termination      " << TerminationName(termination) << ": " << message << "\n";
  return os.str();
}

}  // namespace maploc::graph
